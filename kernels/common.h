/* Shared helpers of the orthorect kernels: WGS84 geodesy, the line table + detector table of the
 * rigorous model (orthorect/model/tables.py is the numpy twin), and small interpolation helpers.
 * Geometry is double precision throughout. Image coordinates are 0-based, integers at pixel
 * centres. */
#ifndef ORTHORECT_COMMON_H
#define ORTHORECT_COMMON_H

#pragma OPENCL EXTENSION cl_khr_fp64 : enable

#define WGS84_A 6378137.0
#define WGS84_F (1.0 / 298.257223563)
#define WGS84_B (WGS84_A * (1.0 - WGS84_F))
#define WGS84_E2 (WGS84_F * (2.0 - WGS84_F))
#define DEG2RAD 0.017453292519943295

/* PoCL (CPU) leaves floor/clamp/isfinite as real calls in vectorised loops: these macros are
 * plain arithmetic. FLOOR_NONNEG is floor for x >= 0 only. */
#define CLAMPI(v, lo, hi) ((v) < (lo) ? (lo) : ((v) > (hi) ? (hi) : (v)))
#define FLOOR_NONNEG(x) ((int)(x))
#define IS_NUM(x) ((x) == (x))
#define IS_FINITE(x) ((x) - (x) == 0.0) /* false for NaN and +-inf */
/* helpers of per-pixel kernels are always inlined: a call left in the work-item loop stops
 * PoCL's vectoriser (measured: grid_coords and dem_sample were not inlined, cost 565 > 562,
 * and the whole per-pixel loop ran scalar) */
#define ALWAYS_INLINE inline __attribute__((always_inline))

/* (column, row) of the flat index i of a row-major tile `width` pixels wide, without an integer
 * division (PoCL does not vectorise one: it costs more than the pixel's geometry). (i + 0.5) /
 * width lies at least 0.5 / width from an integer, far beyond the product's rounding error
 * (i * 2^-51 / width) for any i < 2^31, so the truncation is the exact quotient. */
ALWAYS_INLINE double2 tile_xy(int i, int width) {
    double fy = (double)(int)(((double)i + 0.5) * (1.0 / (double)width));
    return (double2)((double)i - fy * (double)width, fy);
}

/* geodetic (radians, metres) -> ECEF (metres) */
inline double3 geodetic_to_ecef(double lon, double lat, double h) {
    double sl = sin(lat), cl = cos(lat);
    double n = WGS84_A / sqrt(1.0 - WGS84_E2 * sl * sl);
    return (double3)((n + h) * cl * cos(lon), (n + h) * cl * sin(lon),
                     (n * (1.0 - WGS84_E2) + h) * sl);
}

/* ECEF -> geodetic (radians, metres): Bowring's start then three Newton-like refinements;
 * better than 1e-9 m for heights from -10 km to 100 km (checked against ERFA in the tests). */
inline double3 ecef_to_geodetic(double3 p) {
    double lon = atan2(p.y, p.x);
    double r = hypot(p.x, p.y);
    double ep2 = WGS84_E2 / (1.0 - WGS84_E2);
    double beta = atan2(p.z * WGS84_A, r * WGS84_B);
    double lat = atan2(p.z + ep2 * WGS84_B * pown(sin(beta), 3),
                       r - WGS84_E2 * WGS84_A * pown(cos(beta), 3));
    for (int i = 0; i < 3; i++) {
        beta = atan2((1.0 - WGS84_F) * sin(lat), cos(lat));
        lat = atan2(p.z + ep2 * WGS84_B * pown(sin(beta), 3),
                    r - WGS84_E2 * WGS84_A * pown(cos(beta), 3));
    }
    double sl = sin(lat), cl = cos(lat);
    double n = WGS84_A / sqrt(1.0 - WGS84_E2 * sl * sl);
    double h = r * cl + p.z * sl - WGS84_A * sqrt(1.0 - WGS84_E2 * sl * sl);
    return (double3)(lon, lat, h);
}

/* ---- the line table: S(l) and R_ITRF<-cam(l) at integer lines, linear between them ---- */
typedef struct {
    __global const double *pos;  /* n * 3 */
    __global const double *rot;  /* n * 9, row major */
    int first;                   /* image line of row 0 */
    int n;
} line_table;

inline void line_state(const line_table *t, double line, double3 *s, double *r) {
    double x = line - (double)t->first;
    int k = (int)floor(x);
    k = clamp(k, 0, t->n - 2);
    double f = x - (double)k;
    __global const double *p0 = t->pos + 3 * k;
    *s = (double3)(p0[0] + f * (p0[3] - p0[0]), p0[1] + f * (p0[4] - p0[1]),
                   p0[2] + f * (p0[5] - p0[2]));
    __global const double *r0 = t->rot + 9 * k;
    for (int i = 0; i < 9; i++) r[i] = r0[i] + f * (r0[9 + i] - r0[i]);
}

/* ---- the detector table: (psi_x, psi_y) per detector, linear between them, plus the linear
 * LOS correction psi' = psi + a + b*line + c*sample (seed 000 eq. 14) ---- */
typedef struct {
    __global const double *psi;  /* n * 2: psi_x, psi_y */
    int n;
    double cx[3], cy[3];         /* correction (zeros when none) */
} detector_table;

/* camera-frame direction as tangents (x/-z, y/-z) = (-tan psi_y, tan psi_x) (seed 000 eq. 3) */
inline double2 detector_tangents(const detector_table *d, double line, double sample) {
    int k = clamp((int)floor(sample), 0, d->n - 2);
    double f = sample - (double)k;
    __global const double *q = d->psi + 2 * k;
    double px = q[0] + f * (q[2] - q[0]);
    double py = q[1] + f * (q[3] - q[1]);
    px += d->cx[0] + d->cx[1] * line + d->cx[2] * sample;
    py += d->cy[0] + d->cy[1] * line + d->cy[2] * sample;
    return (double2)(-tan(py), tan(px));
}

/* unit camera-frame look vector (seed 000 eqs. 2-3) */
inline double3 detector_vector(const detector_table *d, double line, double sample) {
    double2 t = detector_tangents(d, line, sample);
    return normalize((double3)(t.x, t.y, -1.0));
}

/* R^T (P - S): the ground point's direction in the camera frame, as tangents */
inline double2 ground_tangents(const line_table *t, double line, double3 p) {
    double3 s;
    double r[9];
    line_state(t, line, &s, r);
    double3 d = p - s;
    double cx = r[0] * d.x + r[3] * d.y + r[6] * d.z;
    double cy = r[1] * d.x + r[4] * d.y + r[7] * d.z;
    double cz = r[2] * d.x + r[5] * d.y + r[8] * d.z;
    return (double2)(cx / -cz, cy / -cz);
}

/* ---- bilinear interpolation in coarse grids of doubles (rows x cols, step in pixels); the
 * cell and weights of a pixel are computed once and applied to every grid of the tile ---- */
typedef struct {
    int k;          /* flat index of the cell's first node */
    int cols;
    double ax, ay;  /* weights along x and y */
} coarse_cell;

ALWAYS_INLINE coarse_cell coarse_locate(int cols, int rows, double step, double px, double py) {
    /* times the reciprocal of a kernel argument: computed once per work-group, where a
     * division per pixel is not vectorised (the same value for a power-of-two step) */
    double fx = px * (1.0 / step), fy = py * (1.0 / step); /* tile pixels: >= 0 */
    int ix = CLAMPI(FLOOR_NONNEG(fx), 0, cols - 2);
    int iy = CLAMPI(FLOOR_NONNEG(fy), 0, rows - 2);
    coarse_cell c = {iy * cols + ix, cols, fx - ix, fy - iy};
    return c;
}

/* bilinear between the four corners v00 (x0, y0), v01 (x1, y0), v10 (x0, y1), v11 (x1, y1) at
 * weights ax, ay: the one expression every coarse-grid interpolation uses (the fused pass of
 * fused.cl caches the corners of a cell and gives the same values) */
ALWAYS_INLINE double bilin4(double v00, double v01, double v10, double v11, double ax,
                            double ay) {
    return (v00 * (1.0 - ax) + v01 * ax) * (1.0 - ay) + (v10 * (1.0 - ax) + v11 * ax) * ay;
}

/* Maximum-mipmap traversal of a DEM (Tevs, Ihrke & Seidel, I3D 2008), shared by occlusion.cl
 * (a line of sight over the DEM) and ray.cl (a ray down onto it). pyr: the pyramid levels 1..
 * one after the other, lv[3 (L-1) .. 3 (L-1) + 2] = offset, rows, cols of level L (built on the
 * host by orthorect.engine.occlusion.max_pyramid). */

/* the bound of block (br, bc) of level >= 1 */
ALWAYS_INLINE double pyramid_bound(__global const float *pyr, __constant int *lv, int level,
                                   int br, int bc) {
    return (double)pyr[lv[3 * level - 3] + br * lv[3 * level - 1] + bc];
}

/* the t in [t, t_max] where the line (r0 + ur t, c0 + uc t) in cell coordinates leaves block
 * (br, bc) of level `level` (2^level quads a side; the grid's last row r_last and column c_last
 * end it too); iur, iuc: 1 / ur, 1 / uc (an axis with u = 0 never ends the block) */
ALWAYS_INLINE double pyramid_block_exit(double r0, double c0, double ur, double uc, double iur,
                                        double iuc, int br, int bc, int level, double r_last,
                                        double c_last, double t, double t_max) {
    double size = (double)(1 << level);
    double t_out = t_max;
    if (ur != 0.0) {
        double hi = (br + 1) * size < r_last ? (br + 1) * size : r_last;
        double te = ((ur > 0.0 ? hi : br * size) - r0) * iur;
        t_out = t_out < te ? t_out : te;
    }
    if (uc != 0.0) {
        double hi = (bc + 1) * size < c_last ? (bc + 1) * size : c_last;
        double te = ((uc > 0.0 ? hi : bc * size) - c0) * iuc;
        t_out = t_out < te ? t_out : te;
    }
    return t_out > t ? t_out : t;
}

ALWAYS_INLINE double coarse_apply(__global const double *g, coarse_cell c) {
    __global const double *r0 = g + c.k;
    __global const double *r1 = r0 + c.cols;
    return bilin4(r0[0], r0[1], r1[0], r1[1], c.ax, c.ay);
}

inline double coarse_bilinear(__global const double *g, int cols, int rows, double step,
                              double px, double py) {
    double fx = px / step, fy = py / step;
    int ix = clamp((int)floor(fx), 0, cols - 2);
    int iy = clamp((int)floor(fy), 0, rows - 2);
    double ax = fx - ix, ay = fy - iy;
    __global const double *r0 = g + iy * cols + ix;
    __global const double *r1 = r0 + cols;
    return (r0[0] * (1.0 - ax) + r0[1] * ax) * (1.0 - ay) + (r1[0] * (1.0 - ax) + r1[1] * ax) * ay;
}

/* kernel arguments of the tables (orthorect.engine.inverse.DeviceTables.args) */
#define TABLE_ARGS                                                                        \
    __global const double *line_pos, __global const double *line_rot, int first_line,    \
        int n_lines, __global const double *psi, int n_det, __constant const double *corr, \
        __constant const double *guess, double tol, int max_iter, double limit

#define TABLE_SETUP                                                      \
    line_table lt = {line_pos, line_rot, first_line, n_lines};           \
    detector_table dt;                                                   \
    dt.psi = psi;                                                        \
    dt.n = n_det;                                                        \
    for (int i = 0; i < 3; i++) {                                        \
        dt.cx[i] = corr[i];                                              \
        dt.cy[i] = corr[3 + i];                                          \
    }

#endif
