/* RPC00B evaluation per output pixel (ground -> image).
 * numpy twin: orthorect.rpc.model.Rpc.project; host wrapper: orthorect.engine.rpc.
 * coefficients: 80 doubles (line num, line den, samp num, samp den, 20 each, RPC00B order),
 * norm: 16 doubles (line_off, samp_off, lat_off, lon_off, h_off, then the five scales, then
 * the bias compensation a0 a1 a2 b0 b1 b2: line' = line + a0 + a1 line + a2 sample, ...). */
#include "common.h"

inline double rpc_poly(__constant const double *c, double x, double y, double z) {
    return c[0] + c[1] * x + c[2] * y + c[3] * z + c[4] * x * y + c[5] * x * z + c[6] * y * z +
           c[7] * x * x + c[8] * y * y + c[9] * z * z + c[10] * x * y * z + c[11] * x * x * x +
           c[12] * x * y * y + c[13] * x * z * z + c[14] * x * x * y + c[15] * y * y * y +
           c[16] * y * z * z + c[17] * x * x * z + c[18] * y * y * z + c[19] * z * z * z;
}

inline double2 rpc_project(__constant const double *c, __constant const double *nm, double lon,
                           double lat, double h) {
    double x = (lon - nm[3]) / nm[8], y = (lat - nm[2]) / nm[7], z = (h - nm[4]) / nm[9];
    double l = rpc_poly(c, x, y, z) / rpc_poly(c + 20, x, y, z) * nm[5] + nm[0];
    double s = rpc_poly(c + 40, x, y, z) / rpc_poly(c + 60, x, y, z) * nm[6] + nm[1];
    return (double2)(l + nm[10] + nm[11] * l + nm[12] * s, s + nm[13] + nm[14] * l + nm[15] * s);
}

/* every pixel of a tile (or those in idx when n_idx > 0): ground point -> RPC image point.
 * The same arguments as ortho_exact (grid3d.cl) so that the pipeline launches either; the RPC
 * is a closed form, so start / has_start (a first guess per pixel) are not used. */
__kernel void ortho_rpc(__global double *out, int width, int height, __global const int *idx,
                        int n_idx, __global const double *start, int has_start, GROUND_ARGS,
                        __constant const double *coef, __constant const double *norm) {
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
