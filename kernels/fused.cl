/* The fused tile pass of grid mode: per output pixel the DEM height (ground.cl), the source
 * (line, sample) from the tile's 3-D inverse grid (grid3d.cl), the resampling of the source window
 * read in the image's own type and the conversion to the output type (resample.cl), in one
 * work-item. The 16 bytes of coordinates per pixel are never written to memory and read back, the
 * source window is not converted to float32 on the host, and one launch replaces three.
 *
 * Same arithmetic as ortho_grid_fused followed by resample and to_<int>, so the same values
 * (tested equal, bit for bit); numpy twin: their twins composed
 * (orthorect.engine.reference_ortho.ortho_grid, orthorect.engine.reference.resample,
 * orthorect.engine.resample.to_dtype); host wrapper: orthorect.engine.fused.grid_resample. */
#include "common.h"

RESAMPLE_AT(u8, uchar, uchar, to_uint8_value)
RESAMPLE_AT(u16, ushort, ushort, to_uint16_value)
RESAMPLE_AT(i16, short, short, to_int16_value)

/* One work-item per run of FUSED_RUN pixels along a tile row (fused_runs on the host): the
 * pixels of a run share their coarse-grid cell (16 px) and grid cell (4..64 px) most of the time,
 * so the 12 coarse-grid and 40 grid values are loaded once per cell, not once per pixel (on CPUs
 * the vectorised per-pixel kernels spend most of their time in these scattered loads); each
 * pixel then evaluates the same expressions as the per-pixel kernels. has_geoid = 0: the geoid
 * grid is all zeros and not read (h + 0 is h).
 * out: bands x (width * height) of OT; src: bands x src_rows x src_cols of ST */
#define FUSED_RUN 16

ALWAYS_INLINE void fused_corners(__global const double *g, coarse_cell c, double *v) {
    __global const double *r0 = g + c.k;
    __global const double *r1 = r0 + c.cols;
    v[0] = r0[0];
    v[1] = r0[1];
    v[2] = r1[0];
    v[3] = r1[1];
}

#define FUSED_KERNEL(NAME, SFX, ST, OT)                                                          \
    __kernel void NAME(__global OT *out, int width, int height, GROUND_ARGS, GRID_ARGS,          \
                       __global const ST *src, int bands, int src_rows, int src_cols, int row0,  \
                       int col0, int img_lines, int img_samples, int method, float src_nodata,   \
                       int has_src_nodata, float dst_nodata, double out_nodata, int has_geoid) { \
        int runs = (width + FUSED_RUN - 1) / FUSED_RUN;                                          \
        int wi = get_global_id(0);                                                               \
        if (wi >= runs * height) return;                                                         \
        int y = wi / runs; /* once per run */                                                    \
        int x0 = (wi - y * runs) * FUSED_RUN;                                                    \
        int x1 = x0 + FUSED_RUN < width ? x0 + FUSED_RUN : width;                                \
        size_t n = (size_t)width * (size_t)height;                                               \
        double py = (double)y;                                                                   \
        int ck = -1, gk = -1;                                                                    \
        double vr[4], vc[4], ve[4], wxy[4], qv[40];                                              \
        for (int x = x0; x < x1; x++) {                                                          \
            double px = (double)x;                                                               \
            coarse_cell cc = coarse_locate(g_cols, g_rows, g_step, px, py);                      \
            if (cc.k != ck) {                                                                    \
                ck = cc.k;                                                                       \
                fused_corners(g_drow, cc, vr);                                                   \
                fused_corners(g_dcol, cc, vc);                                                   \
                if (has_geoid) fused_corners(g_geoid, cc, ve);                                   \
            }                                                                                    \
            /* pixel_height (ground.cl) from the cached corners */                               \
            double r = bilin4(vr[0], vr[1], vr[2], vr[3], cc.ax, cc.ay);                         \
            double c = bilin4(vc[0], vc[1], vc[2], vc[3], cc.ax, cc.ay);                         \
            double h = dem_sample(dem, dem_rows, dem_cols, r, c, bicubic);                       \
            if (has_geoid) h = h + bilin4(ve[0], ve[1], ve[2], ve[3], cc.ax, cc.ay);             \
            double2 ls = (double2)(NAN, NAN);                                                    \
            if (IS_NUM(h)) { /* grid_coords (grid3d.cl) from the cached cell */                  \
                int cell = grid_cell(gx, gy, gstep, px, py, wxy);                                \
                if (cell != gk) {                                                                \
                    gk = cell;                                                                   \
                    grid_cell_values(grid, gx, gy, levels, cell, qv);                            \
                }                                                                                \
                ls = grid_sum(qv, wxy, levels, h0, dh, h, levels);                                       \
            }                                                                                    \
            resample_at_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,             \
                              img_samples, ls.x, ls.y, out, n, (size_t)y * (size_t)width + x,    \
                              method, src_nodata, has_src_nodata, dst_nodata, out_nodata);       \
        }                                                                                        \
    }
FUSED_KERNEL(fused_grid_uint8, u8, uchar, uchar)
FUSED_KERNEL(fused_grid_uint16, u16, ushort, ushort)
FUSED_KERNEL(fused_grid_int16, i16, short, short)
FUSED_KERNEL(fused_grid_float32, f32, float, float)
