/* True ortho: is an output pixel's ground point hidden from the sensor by the DEM surface?
 * numpy twin: orthorect.engine.occlusion.occlusion_reference; host wrapper: same module.
 *
 * Geometry (docs/true-ortho.md). P is the pixel's ground point: DEM cell coordinates (r0, c0)
 * from the coarse grids of ground.cl and its height z_P on the bilinear DEM surface (the DEM's
 * own values, the geoid left out: it is constant to < 2 cm over a line of sight's few hundred
 * metres). The line of sight from P towards the sensor at P's imaging time is, in DEM cell
 * coordinates x height, the straight line
 *     (r, c, z)(t) = (r0 + ur t, c0 + uc t, z_P + t),   t >= 0 metres of height,
 * (ur, uc) the displacement in cells per metre of height, computed by the host on coarse nodes
 * (two heights of one image point) and interpolated here. P is hidden when the bilinear surface
 * rises above the line by more than eps somewhere with 0 < t <= z_max - z_P.
 *
 * Traversal: a maximum pyramid over the DEM's bilinear quads (level 0: quad (i, j) spans cells
 * [i, i+1] x [j, j+1], its value the largest of its 4 corners, which bounds the bilinear surface
 * over it, read from the DEM; level L >= 1 from the host: the largest of 2 x 2 blocks of level
 * L-1) -- Tevs, Ihrke & Seidel's maximum mipmaps (I3D 2008). The line rises, so where its height
 * at the entry of a block is above the block's bound + eps nothing in the block can hide P: the
 * march jumps to the block's exit and climbs a level; otherwise it descends, and in a level-0
 * quad it solves exactly: surface minus line is a quadratic in t over the quad (bilinear of two
 * linear functions), whose largest value over the quad's t interval is at an end or at the
 * vertex. Exact for the bilinear surface at any step count: vertical walls (one quad wide),
 * towers of any height, any view angle, nadir (ur = uc = 0: P's own quad up to z_max).
 *
 * Output per pixel: 0 visible, 1 hidden, 255 outside the image (coordinates NaN or beyond the
 * pixel area) or without DEM height. */
#include "common.h"

#define OCC_MAX_ITER 65536
/* min / max without the library calls (PoCL makes fmin / fmax calls; see to_<int> kernels) */
#define OCC_MIN(a, b) ((a) < (b) ? (a) : (b))
#define OCC_MAX(a, b) ((a) > (b) ? (a) : (b))

/* whether the surface of quad (qr, qc) rises above line + eps for some t in [t0, t1]:
 * surface - line = a t^2 + b t + c over the quad (fr = ar + ur t, fc = ac + uc t), its largest
 * value over [t0, t1] at an end or at the vertex; NaN corners (no value) never hide */
inline int occ_quad_hides(__global const float *z, int cols, int qr, int qc, double r0,
                          double c0, double ur, double uc, double zp_eps, double t0,
                          double t1) {
    __global const float *p = z + qr * cols + qc;
    double z00 = p[0], z01 = p[1], z10 = p[cols], z11 = p[cols + 1];
    double ar = r0 - qr, ac = c0 - qc;
    double dc = z01 - z00, dr = z10 - z00, dx = z00 - z01 - z10 + z11;
    double a = dx * ur * uc;
    double b = dc * uc + dr * ur + dx * (ar * uc + ac * ur) - 1.0;
    double c = z00 + dc * ac + dr * ar + dx * ar * ac - zp_eps;
    double f0 = (a * t0 + b) * t0 + c, f1 = (a * t1 + b) * t1 + c;
    if (f0 > 0.0 || f1 > 0.0) return 1;
    if (a < 0.0) {
        double tv = -b / (2.0 * a);
        if (tv > t0 && tv < t1 && (a * tv + b) * tv + c > 0.0) return 1;
    }
    return 0;
}

/* 0 visible, 1 hidden: the march described above. pyr: the pyramid levels 1.. one after the
 * other, lv[3 (L-1) .. 3 (L-1) + 2] = offset, rows, cols of level L; levels counts level 0. */
inline uchar occ_march(__global const float *z, int rows, int cols, __global const float *pyr,
                       __constant int *lv, int levels, double r0, double c0, double ur,
                       double uc, double zp, double eps, double z_top) {
    const double t_end = z_top - zp;
    const double zp_eps = zp + eps;
    /* exits by multiplication: 1 / u (0 where u = 0: that axis never ends the block) */
    const double iur = ur != 0.0 ? 1.0 / ur : 0.0, iuc = uc != 0.0 ? 1.0 / uc : 0.0;
    /* a nudge past a block's border, in t: 1e-7 cells along the faster axis */
    const double aur = ur < 0.0 ? -ur : ur, auc = uc < 0.0 ? -uc : uc;
    const double umax = OCC_MAX(aur, auc);
    const double nudge = umax > 0.0 ? 1e-7 / umax : 0.0;
    const double r_last = rows - 1, c_last = cols - 1;
    double t = 0.0;
    int level = 0;
    for (int it = 0; it < OCC_MAX_ITER; it++) {
        if (!(t < t_end)) return 0;
        double r = r0 + ur * t, c = c0 + uc * t;
        if (!(r >= 0.0 && c >= 0.0 && r <= r_last && c <= c_last)) return 0; /* left it */
        int qr = CLAMPI(FLOOR_NONNEG(r), 0, rows - 2), qc = CLAMPI(FLOOR_NONNEG(c), 0, cols - 2);
        int br = qr >> level, bc = qc >> level;
        double bound;
        if (level > 0) {
            bound = pyramid_bound(pyr, lv, level, br, bc);
        } else { /* a quad: the largest of its corners (-inf where none has a value) */
            __global const float *p = z + qr * cols + qc;
            float m0 = p[0] > p[1] ? p[0] : p[1], m1 = p[cols] > p[cols + 1] ? p[cols] : p[cols + 1];
            bound = (double)(m0 > m1 ? m0 : m1);
            if (!IS_NUM(bound)) bound = -INFINITY;
        }
        double t_out = pyramid_block_exit(r0, c0, ur, uc, iur, iuc, br, bc, level, r_last,
                                          c_last, t, t_end);
        if (!(zp_eps + t <= bound)) { /* above the whole block (or no value in it): skip it */
            t = t_out + nudge;
            if (level < levels - 1) level++;
            continue;
        }
        if (level > 0) {
            level--;
            continue;
        }
        if (occ_quad_hides(z, cols, qr, qc, r0, c0, ur, uc, zp_eps, t, t_out)) return 1;
        t = t_out + nudge;
    }
    return 0;
}

/* per pixel of a width x height tile: 0 visible, 1 hidden, 255 no image or no DEM height.
 * coords: the tile's (line, sample) per pixel (n x 2, as the resampling reads them; use_coords
 * 0: not given, the host marks the pixels without an image value after resampling); u_r, u_c:
 * coarse grids (u_cols x u_rows, step u_step px) of the line of sight in cells per metre. */
__kernel void occlusion_tile(__global uchar *out, int width, int height,
                             __global const double *coords, int use_coords, int lines,
                             int samples,
                             __global const double *g_drow, __global const double *g_dcol,
                             int g_cols, int g_rows, double g_step,
                             __global const double *u_r, __global const double *u_c,
                             int u_cols, int u_rows, double u_step,
                             __global const float *dem, int dem_rows, int dem_cols,
                             __global const float *pyr, __constant int *lv, int levels,
                             double eps, double z_top) {
    int i = get_global_id(0);
    if (i >= width * height) return;
    if (use_coords) {
        double ln = coords[2 * i], sm = coords[2 * i + 1];
        if (!(ln >= -0.5 && ln <= lines - 0.5 && sm >= -0.5 && sm <= samples - 0.5)) {
            out[i] = 255;
            return;
        }
    }
    double px = (double)(i % width), py = (double)(i / width);
    coarse_cell cc = coarse_locate(g_cols, g_rows, g_step, px, py);
    double r0 = coarse_apply(g_drow, cc), c0 = coarse_apply(g_dcol, cc);
    double zp = dem_bilinear(dem, dem_rows, dem_cols, r0, c0);
    if (!IS_NUM(zp)) {
        out[i] = 255;
        return;
    }
    coarse_cell cu = coarse_locate(u_cols, u_rows, u_step, px, py);
    double ur = coarse_apply(u_r, cu), uc = coarse_apply(u_c, cu);
    out[i] = occ_march(dem, dem_rows, dem_cols, pyr, lv, levels, r0, c0, ur, uc, zp, eps, z_top);
}
