/* Orthorectification coordinates of a tile: for every output pixel the source (line, sample).
 *
 * ortho_exact: ground point of the pixel (ground.cl) then the exact inverse (inverse.cl's
 *              inverse_newton_fast), from the 3-D grid below (at the end of this file).
 * ortho_grid:  the exact inverse sampled on a 3-D grid (tile x, tile y, K heights spanning the
 *              tile's DEM range), interpolated per pixel: bilinear in x, y and Lagrange through
 *              the K levels at the pixel's own DEM height.
 * numpy twins: orthorect.engine.reference_ortho.ortho_exact / ortho_grid; host wrapper:
 * orthorect.engine.tile.TileKernels. */
#include "common.h"

/* Lagrange weights at t of K = 1..5 equally spaced levels 0..K-1 (the grid refines up to 5),
 * written out: no division, no loop with a test per term, no switch (a switch, or a loop whose
 * trip count is an argument, in the per-pixel code stops PoCL's vectoriser; these branches on
 * the uniform K become selects). The weights of levels >= K are 0. */
#define LAGRANGE_WEIGHTS(NAME, T)                                                  \
    ALWAYS_INLINE void NAME(int levels, T t, T *w) {                               \
        T d0 = t, d1 = t - 1.0, d2 = t - 2.0, d3 = t - 3.0, d4 = t - 4.0;          \
        w[0] = 1.0;                                                                \
        w[1] = w[2] = w[3] = w[4] = 0.0;                                           \
        if (levels == 2) {                                                         \
            w[0] = -d1;                                                            \
            w[1] = d0;                                                             \
        } else if (levels == 3) {                                                  \
            w[0] = 0.5 * d1 * d2;                                                  \
            w[1] = -d0 * d2;                                                       \
            w[2] = 0.5 * d0 * d1;                                                  \
        } else if (levels == 4) {                                                  \
            w[0] = (-1.0 / 6.0) * d1 * d2 * d3;                                    \
            w[1] = 0.5 * d0 * d2 * d3;                                             \
            w[2] = -0.5 * d0 * d1 * d3;                                            \
            w[3] = (1.0 / 6.0) * d0 * d1 * d2;                                     \
        } else if (levels == 5) {                                                  \
            w[0] = (1.0 / 24.0) * d1 * d2 * d3 * d4;                               \
            w[1] = (-1.0 / 6.0) * d0 * d2 * d3 * d4;                               \
            w[2] = 0.25 * d0 * d1 * d3 * d4;                                       \
            w[3] = (-1.0 / 6.0) * d0 * d1 * d2 * d4;                               \
            w[4] = (1.0 / 24.0) * d0 * d1 * d2 * d3;                               \
        }                                                                          \
    }
LAGRANGE_WEIGHTS(lagrange_weights, double)
LAGRANGE_WEIGHTS(lagrange_weights4, double4) /* four pixels at once (fused.cl) */

/* grid: K levels x gy x gx nodes x 2 (line, sample); node (j, i) at tile pixel (i*gstep, j*gstep);
 * levels h_k = h0 + k*dh: bilinear in x, y, Lagrange through the K levels at height h.
 * grid_cell: the cell (flat index of its first node at level 0) and the bilinear weights. */
ALWAYS_INLINE int grid_cell(int gx, int gy, double gstep, double px, double py, double *wxy) {
    /* x * (1 / step): the reciprocal of a kernel argument is the same for every work-item, so
     * the compiler computes it once per work-group (a division per pixel costs ~4x more) */
    double fx = px * (1.0 / gstep), fy = py * (1.0 / gstep); /* tile pixels: >= 0 */
    int ix = CLAMPI(FLOOR_NONNEG(fx), 0, gx - 2);
    int iy = CLAMPI(FLOOR_NONNEG(fy), 0, gy - 2);
    double ax = fx - ix, ay = fy - iy;
    wxy[0] = (1 - ax) * (1 - ay);
    wxy[1] = ax * (1 - ay);
    wxy[2] = (1 - ax) * ay;
    wxy[3] = ax * ay;
    return iy * gx + ix;
}

/* the 8 values of a cell at each of the 5 levels (line, sample of its 4 nodes; a level
 * k >= K repeats level K - 1) */
ALWAYS_INLINE void grid_cell_values(__global const double *grid, int gx, int gy, int levels,
                                    int cell, double *qv) {
    for (int k = 0; k < 5; k++) {
        int kk = k < levels ? k : levels - 1;
        __global const double *q = grid + 2 * (kk * gy * gx + cell);
        __global const double *q1 = q + 2 * gx;
        qv[8 * k + 0] = q[0];
        qv[8 * k + 1] = q[1];
        qv[8 * k + 2] = q[2];
        qv[8 * k + 3] = q[3];
        qv[8 * k + 4] = q1[0];
        qv[8 * k + 5] = q1[1];
        qv[8 * k + 6] = q1[2];
        qv[8 * k + 7] = q1[3];
    }
}

/* (line, sample) from a cell's values at height h, summing `terms` levels: 5 (unrolled, the
 * per-pixel kernels: a level k >= K has weight 0 and rereads level K - 1, already summed, which
 * adds exactly 0 or keeps a NaN already there) or K (the same values, fewer operations: the
 * fused pass, whose per-run loop is not vectorised anyway) */
ALWAYS_INLINE double2 grid_sum(const double *qv, const double *wxy, int levels, double h0,
                               double dh, double h, int terms) {
    double t = levels > 1 ? (h - h0) * (1.0 / dh) : 0.0;
    double w[5];
    lagrange_weights(levels, t, w);
    double w00 = wxy[0], w01 = wxy[1], w10 = wxy[2], w11 = wxy[3];
    double l = 0.0, s = 0.0;
    for (int k = 0; k < terms; k++) {
        const double *q = qv + 8 * k;
        l += w[k] * (w00 * q[0] + w01 * q[2] + w10 * q[4] + w11 * q[6]);
        s += w[k] * (w00 * q[1] + w01 * q[3] + w10 * q[5] + w11 * q[7]);
    }
    return (double2)(l, s);
}

ALWAYS_INLINE double2 grid_coords(__global const double *grid, int gx, int gy, int levels,
                                  double gstep, double h0, double dh, double px, double py,
                                  double h) {
    double wxy[4], qv[40];
    int cell = grid_cell(gx, gy, gstep, px, py, wxy);
    grid_cell_values(grid, gx, gy, levels, cell, qv);
    return grid_sum(qv, wxy, levels, h0, dh, h, 5);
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
    if (IS_FINITE(h)) {
        double2 xy = tile_xy(i, width);
        ls = grid_coords(grid, gx, gy, levels, gstep, h0, dh, xy.x, xy.y, h);
    }
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* every pixel, heights computed here (tile_heights + ortho_grid in one pass) */
__kernel void ortho_grid_fused(__global double *out, int width, int height, GROUND_ARGS,
                               GRID_ARGS) {
    int i = get_global_id(0);
    if (i >= width * height) return;
    GROUND_SETUP
    double2 xy = tile_xy(i, width);
    double px = xy.x, py = xy.y;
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
    double2 xy = tile_xy(pix, width);
    double px = xy.x, py = xy.y;
    double3 g = pixel_geodetic(&gg, px, py);
    double2 ls = (double2)(NAN, NAN);
    if (IS_FINITE(g.z)) ls = grid_coords(grid, gx, gy, levels, gstep, h0, dh, px, py, g.z);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* ortho_exact: all pixels of the tile, or only those listed in idx (n_idx > 0). Newton
 * (inverse_newton_fast, inverse.cl) starts from
 *   has_start = 2: the 3-D grid of GRID_ARGS at the pixel's own height, interpolated here
 *                  through its K levels only (the grid's coordinates in the same pass: no
 *                  coordinate image written and read back, the height computed once);
 *   has_start = 1: start[2 * pix] (a first guess per pixel);
 *   else, or where the start is not finite: the scene's affine guess. */
__kernel void ortho_exact(__global double *restrict out, int width, int height,
                          __global const int *idx, int n_idx, __global const double *start,
                          int has_start, GROUND_ARGS, GRID_ARGS, TABLE_ARGS) {
    int i = get_global_id(0);
    int n = n_idx > 0 ? n_idx : width * height;
    if (i >= n) return;
    int pix = n_idx > 0 ? idx[i] : i;
    GROUND_SETUP
    TABLE_SETUP
    double2 xy = tile_xy(pix, width);
    double3 g = pixel_geodetic(&gg, xy.x, xy.y);
    double2 ls = (double2)(NAN, NAN);
    if (IS_FINITE(g.z)) {
        double3 p = geodetic_to_ecef_arith(g.x * DEG2RAD, g.y * DEG2RAD, g.z);
        double l0 = NAN, s0 = NAN;
        if (has_start == 2) { /* grid_coords' sum, over the K levels only */
            double wxy[4], w[5];
            int cell = grid_cell(gx, gy, gstep, xy.x, xy.y, wxy);
            lagrange_weights(levels, levels > 1 ? (g.z - h0) * (1.0 / dh) : 0.0, w);
            l0 = s0 = 0.0;
            for (int k = 0; k < levels; k++) {
                __global const double *q = grid + 2 * (k * gy * gx + cell);
                __global const double *q1 = q + 2 * gx;
                l0 += w[k] * (wxy[0] * q[0] + wxy[1] * q[2] + wxy[2] * q1[0] + wxy[3] * q1[2]);
                s0 += w[k] * (wxy[0] * q[1] + wxy[1] * q[3] + wxy[2] * q1[1] + wxy[3] * q1[3]);
            }
        } else if (has_start == 1) {
            l0 = start[2 * pix];
            s0 = start[2 * pix + 1];
        }
        ls = inverse_fast_from(&lt, &dt, guess, p, l0, s0, tol, max_iter, limit);
    }
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}
