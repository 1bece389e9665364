/* Output pixel -> geodetic -> ECEF, from coarse grids computed by pyproj on the host (the
 * kernels never call PROJ). numpy twin: orthorect.engine.reference_ortho.pixel_geodetic;
 * host wrapper: orthorect.engine.tile.
 *
 * Coarse grids (rows x cols doubles, node (i, j) at tile pixel (j*step, i*step)): lon, lat
 * (degrees), the DEM cell coordinates drow, dcol of the same points (in the DEM window), and the
 * geoid undulation (metres, zeros when the DEM is ellipsoidal). */
#include "common.h"

typedef struct {
    __global const double *lon, *lat, *drow, *dcol, *geoid;
    int cols, rows;
    double step;
    __global const float *dem;
    int dem_rows, dem_cols, bicubic;
} ground_grid;

/* geodetic lon, lat (degrees) and ellipsoidal height (m; NaN outside the DEM or in a hole) */
ALWAYS_INLINE double3 pixel_geodetic(const ground_grid *g, double px, double py) {
    coarse_cell cc = coarse_locate(g->cols, g->rows, g->step, px, py);
    double r = coarse_apply(g->drow, cc), c = coarse_apply(g->dcol, cc);
    double h = dem_sample(g->dem, g->dem_rows, g->dem_cols, r, c, g->bicubic) +
               coarse_apply(g->geoid, cc);
    return (double3)(coarse_apply(g->lon, cc), coarse_apply(g->lat, cc), h);
}

/* the ellipsoidal height only (NaN: no DEM value) */
ALWAYS_INLINE double pixel_height(const ground_grid *g, double px, double py) {
    coarse_cell cc = coarse_locate(g->cols, g->rows, g->step, px, py);
    double r = coarse_apply(g->drow, cc), c = coarse_apply(g->dcol, cc);
    return dem_sample(g->dem, g->dem_rows, g->dem_cols, r, c, g->bicubic) +
           coarse_apply(g->geoid, cc);
}

#define GROUND_ARGS                                                                           \
    __global const double *g_lon, __global const double *g_lat, __global const double *g_drow, \
        __global const double *g_dcol, __global const double *g_geoid, int g_cols, int g_rows, \
        double g_step, __global const float *dem, int dem_rows, int dem_cols, int bicubic

#define GROUND_SETUP                                                                   \
    ground_grid gg = {g_lon, g_lat, g_drow, g_dcol, g_geoid, g_cols, g_rows, g_step, dem, \
                      dem_rows, dem_cols, bicubic};

/* per pixel of a width x height tile: the ellipsoidal height (NaN: no DEM value) */
__kernel void tile_heights(__global double *out, int width, int height, GROUND_ARGS) {
    int i = get_global_id(0);
    if (i >= width * height) return;
    GROUND_SETUP
    double2 xy = tile_xy(i, width);
    out[i] = pixel_height(&gg, xy.x, xy.y);
}
