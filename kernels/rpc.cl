/* RPC00B evaluation per output pixel (ground -> image).
 * numpy twin: orthorect.rpc.model.Rpc.project; host wrapper: orthorect.engine.rpc.
 * coef4: 20 x 4 doubles, row i = term i of (line num, line den, samp num, samp den) (RPC00B
 * order), so the four polynomials are summed at once as one double4 per term;
 * norm: 19 doubles (line_off, samp_off, lat_off, lon_off, h_off, then the five scales, then
 * the bias compensation a0 a1 a2 b0 b1 b2: line' = line + a0 + a1 line + a2 sample, ..., then
 * 1 / lat_scale, 1 / lon_scale, 1 / h_scale: the normalisation multiplies, 4.5e-13 px from the
 * twin's division on the bench tile, 7 % of the kernel's time). */
#include "common.h"

/* the 20 RPC00B monomials of normalised (x, y, z), each formed once as the twin's rpc_terms
 * forms it (the same products in the same order), then the four polynomials as
 * sum_i t_i (num_l, den_l, num_s, den_s)_i: 16 products and 20 double4 multiply-adds, where
 * evaluating each polynomial's terms anew took ~180 scalar products */
ALWAYS_INLINE double2 rpc_project(__constant const double4 *c, __constant const double *nm,
                                  double lon, double lat, double h) {
    double x = (lon - nm[3]) * nm[17], y = (lat - nm[2]) * nm[16], z = (h - nm[4]) * nm[18];
    double xy = x * y, xz = x * z, yz = y * z, xx = x * x, yy = y * y, zz = z * z;
    double t[20] = {1.0, x, y, z, xy, xz, yz, xx, yy, zz,
                    xy * z, xx * x, xy * y, xz * z, xx * y, yy * y, yz * z, xx * z, yy * z,
                    zz * z};
    double4 acc = c[0];
    for (int i = 1; i < 20; i++) acc += t[i] * c[i];
    double2 q = (double2)(acc.x, acc.z) / (double2)(acc.y, acc.w);
    double l = q.x * nm[5] + nm[0];
    double s = q.y * nm[6] + nm[1];
    return (double2)(l + nm[10] + nm[11] * l + nm[12] * s, s + nm[13] + nm[14] * l + nm[15] * s);
}

/* every pixel of a tile (or those in idx when n_idx > 0): ground point -> RPC image point.
 * The same arguments as ortho_exact (grid3d.cl) so that the pipeline launches either; the RPC
 * is a closed form, so start / has_start and the grid (a first guess per pixel) are not used. */
__kernel void ortho_rpc(__global double *restrict out, int width, int height,
                        __global const int *idx, int n_idx, __global const double *start,
                        int has_start, GROUND_ARGS, GRID_ARGS, __constant const double4 *coef,
                        __constant const double *norm) {
    int i = get_global_id(0);
    int n = n_idx > 0 ? n_idx : width * height;
    if (i >= n) return;
    int pix = n_idx > 0 ? idx[i] : i;
    GROUND_SETUP
    double2 xy = tile_xy(pix, width);
    double3 g = pixel_geodetic(&gg, xy.x, xy.y);
    double2 ls = (double2)(NAN, NAN);
    if (IS_NUM(g.z)) ls = rpc_project(coef, norm, g.x, g.y, g.z);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}
