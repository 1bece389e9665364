/* Orthorectification coordinates of a tile: for every output pixel the source (line, sample).
 *
 * ortho_exact: ground point of the pixel (ground.cl) then the exact inverse (inverse.cl).
 * ortho_grid:  the exact inverse sampled on a 3-D grid (tile x, tile y, K heights spanning the
 *              tile's DEM range), interpolated per pixel: bilinear in x, y and Lagrange through
 *              the K levels at the pixel's own DEM height.
 * numpy twins: orthorect.engine.reference_ortho.ortho_exact / ortho_grid; host wrapper:
 * orthorect.engine.tile.TileKernels. */
#include "common.h"

/* all pixels of the tile, or only those listed in idx (n_idx > 0); Newton starts from
 * start[2 * pix] (e.g. the grid's coordinates) when has_start, else from the affine guess */
__kernel void ortho_exact(__global double *out, int width, int height,
                          __global const int *idx, int n_idx, __global const double *start,
                          int has_start, GROUND_ARGS, TABLE_ARGS) {
    int i = get_global_id(0);
    int n = n_idx > 0 ? n_idx : width * height;
    if (i >= n) return;
    int pix = n_idx > 0 ? idx[i] : i;
    GROUND_SETUP
    TABLE_SETUP
    double3 g = pixel_geodetic(&gg, (double)(pix % width), (double)(pix / width));
    double2 ls = (double2)(NAN, NAN);
    if (isfinite(g.z)) {
        double3 p = geodetic_to_ecef(g.x * DEG2RAD, g.y * DEG2RAD, g.z);
        double l0 = has_start ? start[2 * pix] : NAN, s0 = has_start ? start[2 * pix + 1] : NAN;
        if (isfinite(l0) && isfinite(s0))
            ls = inverse_newton(&lt, &dt, p, l0, s0, tol, max_iter, limit);
        else
            ls = inverse_exact(&lt, &dt, guess, p, tol, max_iter, limit);
    }
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* Lagrange weights at t of K = 1..5 equally spaced levels 0..K-1 (the grid refines up to 5),
 * written out: no division, no loop with a test per term */
inline void lagrange_weights(int levels, double t, double *w) {
    double d0 = t, d1 = t - 1.0, d2 = t - 2.0, d3 = t - 3.0, d4 = t - 4.0;
    switch (levels) {
    case 2:
        w[0] = -d1;
        w[1] = d0;
        break;
    case 3:
        w[0] = 0.5 * d1 * d2;
        w[1] = -d0 * d2;
        w[2] = 0.5 * d0 * d1;
        break;
    case 4:
        w[0] = (-1.0 / 6.0) * d1 * d2 * d3;
        w[1] = 0.5 * d0 * d2 * d3;
        w[2] = -0.5 * d0 * d1 * d3;
        w[3] = (1.0 / 6.0) * d0 * d1 * d2;
        break;
    case 5:
        w[0] = (1.0 / 24.0) * d1 * d2 * d3 * d4;
        w[1] = (-1.0 / 6.0) * d0 * d2 * d3 * d4;
        w[2] = 0.25 * d0 * d1 * d3 * d4;
        w[3] = (-1.0 / 6.0) * d0 * d1 * d2 * d4;
        w[4] = (1.0 / 24.0) * d0 * d1 * d2 * d3;
        break;
    default:
        w[0] = 1.0;
    }
}

/* grid: K levels x gy x gx nodes x 2 (line, sample); node (j, i) at tile pixel (i*gstep, j*gstep);
 * levels h_k = h0 + k*dh: bilinear in x, y, Lagrange through the K levels at height h */
inline double2 grid_coords(__global const double *grid, int gx, int gy, int levels, double gstep,
                           double h0, double dh, double px, double py, double h) {
    /* x * (1 / step): the reciprocal of a kernel argument is the same for every work-item, so
     * the compiler computes it once per work-group (a division per pixel costs ~4x more) */
    double fx = px * (1.0 / gstep), fy = py * (1.0 / gstep); /* tile pixels: >= 0 */
    int ix = CLAMPI(FLOOR_NONNEG(fx), 0, gx - 2);
    int iy = CLAMPI(FLOOR_NONNEG(fy), 0, gy - 2);
    double ax = fx - ix, ay = fy - iy;
    double w00 = (1 - ax) * (1 - ay), w01 = ax * (1 - ay), w10 = (1 - ax) * ay, w11 = ax * ay;
    double t = levels > 1 ? (h - h0) * (1.0 / dh) : 0.0;
    double w[5];
    lagrange_weights(levels, t, w);
    double l = 0.0, s = 0.0;
    for (int k = 0; k < levels; k++) {
        __global const double *q = grid + 2 * ((k * gy + iy) * gx + ix);
        __global const double *q1 = q + 2 * gx;
        l += w[k] * (w00 * q[0] + w01 * q[2] + w10 * q1[0] + w11 * q1[2]);
        s += w[k] * (w00 * q[1] + w01 * q[3] + w10 * q1[1] + w11 * q1[3]);
    }
    return (double2)(l, s);
}

#define GRID_ARGS                                                                    \
    __global const double *grid, int gx, int gy, int levels, double gstep, double h0, \
        double dh

/* every pixel, heights from tile_heights */
__kernel void ortho_grid(__global double *out, int width, int height,
                         __global const double *heights, GRID_ARGS) {
    int i = get_global_id(0);
    if (i >= width * height) return;
    double h = heights[i];
    double2 ls = (double2)(NAN, NAN);
    if (isfinite(h))
        ls = grid_coords(grid, gx, gy, levels, gstep, h0, dh, (double)(i % width),
                         (double)(i / width), h);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* every pixel, heights computed here (tile_heights + ortho_grid in one pass) */
__kernel void ortho_grid_fused(__global double *out, int width, int height, GROUND_ARGS,
                               GRID_ARGS) {
    int i = get_global_id(0);
    if (i >= width * height) return;
    GROUND_SETUP
    double px = (double)(i % width), py = (double)(i / width);
    double h = pixel_height(&gg, px, py);
    double2 ls = (double2)(NAN, NAN);
    if (IS_NUM(h)) ls = grid_coords(grid, gx, gy, levels, gstep, h0, dh, px, py, h);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* the pixels listed in idx, heights computed here (for the grid error check) */
__kernel void ortho_grid_at(__global double *out, int width, __global const int *idx, int n,
                            GROUND_ARGS, GRID_ARGS) {
    int i = get_global_id(0);
    if (i >= n) return;
    GROUND_SETUP
    int pix = idx[i];
    double px = (double)(pix % width), py = (double)(pix / width);
    double3 g = pixel_geodetic(&gg, px, py);
    double2 ls = (double2)(NAN, NAN);
    if (isfinite(g.z)) ls = grid_coords(grid, gx, gy, levels, gstep, h0, dh, px, py, g.z);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}
