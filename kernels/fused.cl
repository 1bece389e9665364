/* The fused tile pass of grid mode: per output pixel the DEM height (ground.cl), the source
 * (line, sample) from the tile's 3-D inverse grid (grid3d.cl), the resampling of the source window
 * read in the image's own type and the conversion to the output type (resample.cl), in one
 * work-item. The 16 bytes of coordinates per pixel are never written to memory and read back, the
 * source window is not converted to float32 on the host, and one launch replaces three.
 *
 * The same interpolations as ortho_grid_fused followed by resample and to_<int>, evaluated along
 * rows (below): the same values to rounding (coordinates to ~1e-12 px), held to the three
 * kernels and to their numpy twins (orthorect.engine.reference_ortho.ortho_grid,
 * orthorect.engine.reference.resample, orthorect.engine.resample.to_dtype) in
 * tests/test_speed.py; host wrapper: orthorect.engine.fused.grid_resample. */
#include "common.h"

RESAMPLE_AT(u8, uchar, uchar, to_uint8_value)
RESAMPLE_AT(u16, ushort, ushort, to_uint16_value)
RESAMPLE_AT(i16, short, short, to_int16_value)

/* One work-item per run of FUSED_RUN pixels along a tile row (fused_runs on the host). Along a
 * row every bilinear interpolation is linear in x inside a cell: the DEM (row, col) and the
 * geoid from the coarse grids, and each height level's (line, sample) from the 3-D grid, are
 * a + ax * b, with ax the pixel's weight along x in its cell and (a, b) computed once per cell
 * the run enters (the row's weight ay folded in). Left per pixel: the DEM sample, the Lagrange
 * weights through the levels at the pixel's height, the resampling.
 * out: bands x (width * height) of OT; src: bands x src_rows x src_cols of ST */
#define FUSED_RUN 16

/* a cell of a coarse grid (corners r0[0], r0[1] / r0[cols], r0[cols + 1]) along a row of
 * weight ay, as (a, b): the value at weight ax along x is a + ax * b */
ALWAYS_INLINE double2 fused_row(__global const double *r0, int cols, double ay) {
    __global const double *r1 = r0 + cols;
    double a = r0[0] * (1.0 - ay) + r1[0] * ay;
    return (double2)(a, (r0[1] * (1.0 - ay) + r1[1] * ay) - a);
}

/* the same for one level of the 3-D grid, whose nodes are (line, sample) pairs: (a, b) of the
 * line in .s01, of the sample in .s23 */
ALWAYS_INLINE double4 fused_grid_row(__global const double *q, int gx, double ay) {
    __global const double *q1 = q + 2 * gx;
    double la = q[0] * (1.0 - ay) + q1[0] * ay;
    double sa = q[1] * (1.0 - ay) + q1[1] * ay;
    return (double4)(la, (q[2] * (1.0 - ay) + q1[2] * ay) - la, sa,
                     (q[3] * (1.0 - ay) + q1[3] * ay) - sa);
}

/* bilinear resampling of an integer source: resample_at's method 1 without the taps'
 * bookkeeping (an integer tap is finite: a tap of weight 0 adds 0 exactly, and only a source
 * nodata value in a tap of weight > 0, or in the first tap, makes the band's result nodata:
 * resample_at's "used" taps, has_nd the source has a nodata value, nd that value). The taps are
 * clamped to the window only: the host's window holds the support, clamped to the image, of
 * every point inside the image (resample_at's second clamp is its safety net), so that clamp
 * alone gives the same taps. */
#define FUSED_BILINEAR(SFX, ST, OT, CONV)                                                         \
    ALWAYS_INLINE void fused_bilinear_##SFX(                                                      \
        __global const ST *src, int bands, int src_rows, int src_cols, int row0, int col0,        \
        int img_lines, int img_samples, double line, double sample, __global OT *dst, size_t n,   \
        size_t i, int has_nd, float nd, float dst_nodata, double out_nodata) {                    \
        if (!(line >= -0.5 && line <= img_lines - 0.5 && sample >= -0.5 &&                        \
              sample <= img_samples - 0.5)) {                                                     \
            for (int b = 0; b < bands; b++) dst[b * n + i] = CONV(dst_nodata, out_nodata);        \
            return;                                                                               \
        }                                                                                         \
        double fl = resample_floor(line), fs = resample_floor(sample);                           \
        double wl = line - fl, ws = sample - fs;                                                  \
        int l0 = (int)fl - row0, s0 = (int)fs - col0;                                             \
        int ra = RESAMPLE_CLAMP(l0, 0, src_rows - 1);                                             \
        int rb = RESAMPLE_CLAMP(l0 + 1, 0, src_rows - 1);                                         \
        int ca = RESAMPLE_CLAMP(s0, 0, src_cols - 1);                                             \
        int cb = RESAMPLE_CLAMP(s0 + 1, 0, src_cols - 1);                                         \
        const size_t plane = (size_t)src_rows * (size_t)src_cols;                                 \
        __global const ST *pa = src + (size_t)ra * (size_t)src_cols;                              \
        __global const ST *pb = src + (size_t)rb * (size_t)src_cols;                              \
        for (int b = 0; b < bands; b++) {                                                         \
            float aa = pa[ca], ab = pa[cb], ba = pb[ca], bb = pb[cb];                             \
            double va = (double)aa * (1.0 - ws) + (double)ab * ws;                                \
            double vb = (double)ba * (1.0 - ws) + (double)bb * ws;                                \
            int bad = has_nd && (aa == nd || (ws != 0.0 && ab == nd) ||                           \
                                 (wl != 0.0 && (ba == nd || (ws != 0.0 && bb == nd))));           \
            dst[b * n + i] = CONV(bad ? dst_nodata : (float)(va * (1.0 - wl) + vb * wl),          \
                                  out_nodata);                                                    \
            pa += plane;                                                                          \
            pb += plane;                                                                          \
        }                                                                                         \
    }
FUSED_BILINEAR(u8, uchar, uchar, to_uint8_value)
FUSED_BILINEAR(u16, ushort, ushort, to_uint16_value)
FUSED_BILINEAR(i16, short, short, to_int16_value)

/* ---- four pixels at once, for the runs that lie in one coarse cell and one grid cell (all but
 * a tile's last run when the grid step is a multiple of 16): the same expressions as the scalar
 * code, lane by lane, in double4. PoCL does not vectorise the per-run loop across work-items
 * (measured: scalar code, no ymm arithmetic); the explicit vectors are the CPU's SIMD lanes
 * (AVX2: 4 doubles), a GPU runs them one after the other. ---- */
/* b where the mask m (a comparison's: all bits set) is, else a; as bit operations, which PoCL
 * inlines (its select() was a call per use in the vector loop) */
#define SELD(a, b, m) as_double4((as_long4(a) & ~(m)) | (as_long4(b) & (m))) /* double4, long4 */
#define SELI(a, b, m) (((a) & ~(m)) | ((b) & (m)))                           /* int4, int4 */
#define CLAMP4(v, lo, hi) SELI(SELI((v), (int4)(lo), (v) < (lo)), (int4)(hi), (v) > (hi))

/* dem_bilinear of four points (NaN outside the window or next to a hole) */
ALWAYS_INLINE double4 fused_dem4(__global const float *z, int rows, int cols, double4 row,
                                 double4 col) {
    long4 in = (row >= 0.0) & (col >= 0.0) & (row <= (double)(rows - 1)) &
               (col <= (double)(cols - 1));
    row = SELD((double4)0.0, row, in);
    col = SELD((double4)0.0, col, in);
    int4 r = convert_int4(row), c = convert_int4(col); /* >= 0: truncation is floor */
    r = SELI(r, (int4)(rows - 2), r > rows - 2);
    c = SELI(c, (int4)(cols - 2), c > cols - 2);
    double4 fr = row - convert_double4(r), fc = col - convert_double4(c);
    int4 k = r * cols + c;
    float4 a, b, d, e;
    if (k.s0 == k.s1 && k.s0 == k.s2 && k.s0 == k.s3) { /* one DEM cell (cells are larger than
                                                           pixels): its four values once */
        a = (float4)z[k.s0];
        b = (float4)z[k.s0 + 1];
        d = (float4)z[k.s0 + cols];
        e = (float4)z[k.s0 + cols + 1];
    } else {
        a = (float4)(z[k.s0], z[k.s1], z[k.s2], z[k.s3]);
        b = (float4)(z[k.s0 + 1], z[k.s1 + 1], z[k.s2 + 1], z[k.s3 + 1]);
        k += cols;
        d = (float4)(z[k.s0], z[k.s1], z[k.s2], z[k.s3]);
        e = (float4)(z[k.s0 + 1], z[k.s1 + 1], z[k.s2 + 1], z[k.s3 + 1]);
    }
    double4 v = (convert_double4(a) * (1.0 - fc) + convert_double4(b) * fc) * (1.0 - fr) +
                (convert_double4(d) * (1.0 - fc) + convert_double4(e) * fc) * fr;
    return SELD((double4)NAN, v, in);
}

/* floor of values >= -1 (resample_floor) */
ALWAYS_INLINE double4 fused_floor4(double4 x) {
    double4 t = convert_double4(convert_int4(x));
    return SELD(t, t - 1.0, t > x);
}

/* fused_bilinear of four points and the conversion of to_<int>_value (resample.cl), lane by
 * lane in int (the fused integer types fit in one) */
#define FUSED_BILINEAR4(SFX, ST, OT, LO, HI, CONV)                                                \
    ALWAYS_INLINE void fused_bilinear4_##SFX(                                                     \
        __global const ST *src, int bands, int src_rows, int src_cols, int row0, int col0,        \
        int img_lines, int img_samples, double4 line, double4 sample, __global OT *dst,          \
        size_t n, size_t i, int has_nd, float nd, float dst_nodata, double out_nodata) {          \
        long4 in = (line >= -0.5) & (line <= img_lines - 0.5) & (sample >= -0.5) &                \
                   (sample <= img_samples - 0.5);                                                 \
        if (!(in.s0 | in.s1 | in.s2 | in.s3)) { /* all four outside the image (or NaN) */          \
            OT o = CONV(dst_nodata, out_nodata);                                                  \
            for (int b = 0; b < bands; b++) {                                                     \
                __global OT *d = dst + b * n + i;                                                 \
                d[0] = d[1] = d[2] = d[3] = o;                                                    \
            }                                                                                     \
            return;                                                                               \
        }                                                                                         \
        line = SELD((double4)0.0, line, in);                                                      \
        sample = SELD((double4)0.0, sample, in);                                                  \
        double4 fl = fused_floor4(line), fs = fused_floor4(sample);                               \
        double4 wl = line - fl, ws = sample - fs;                                                 \
        int4 l0 = convert_int4(fl), s0 = convert_int4(fs);                                        \
        int4 ra = CLAMP4(l0 - row0, 0, src_rows - 1), rb = CLAMP4(l0 + 1 - row0, 0, src_rows - 1); \
        int4 ca = CLAMP4(s0 - col0, 0, src_cols - 1), cb = CLAMP4(s0 + 1 - col0, 0, src_cols - 1); \
        int4 ka = ra * src_cols, kb = rb * src_cols;                                              \
        int4 kaa = ka + ca, kab = ka + cb, kba = kb + ca, kbb = kb + cb;                          \
        const size_t plane = (size_t)src_rows * (size_t)src_cols;                                 \
        __global const ST *p = src;                                                               \
        for (int b = 0; b < bands; b++) {                                                         \
            double4 vaa = convert_double4((int4)(p[kaa.s0], p[kaa.s1], p[kaa.s2], p[kaa.s3]));    \
            double4 vab = convert_double4((int4)(p[kab.s0], p[kab.s1], p[kab.s2], p[kab.s3]));    \
            double4 vba = convert_double4((int4)(p[kba.s0], p[kba.s1], p[kba.s2], p[kba.s3]));    \
            double4 vbb = convert_double4((int4)(p[kbb.s0], p[kbb.s1], p[kbb.s2], p[kbb.s3]));    \
            double4 va = vaa * (1.0 - ws) + vab * ws;                                             \
            double4 vb = vba * (1.0 - ws) + vbb * ws;                                             \
            double4 x = convert_double4(convert_float4(va * (1.0 - wl) + vb * wl));               \
            if (has_nd) { /* fused_bilinear's used taps */                                        \
                double d = (double)nd;                                                            \
                long4 bad = (vaa == d) | ((ws != 0.0) & (vab == d)) |                             \
                            ((wl != 0.0) & ((vba == d) | ((ws != 0.0) & (vbb == d))));            \
                x = SELD(x, (double4)(double)dst_nodata, bad);                                    \
            }                                                                                     \
            x = SELD((double4)(double)dst_nodata, x, in);                                         \
            long4 nd = (x != x) | (x == out_nodata);                                              \
            double4 f = x + 0.5;                                                                  \
            int4 k = convert_int4(SELD(f, (double4)0.0, nd | (x <= LO) | (x >= HI)));             \
            double4 kd = convert_double4(k);                                                      \
            k = SELI(k, k - 1, convert_int4(kd > f));                                             \
            k = SELI(k, k - 1, convert_int4(kd == f) & ((k & 1) != 0));                           \
            k = SELI(k, (int4)(int)LO, convert_int4(x <= LO));                                    \
            k = SELI(k, (int4)(int)HI, convert_int4(x >= HI));                                    \
            k = SELI(k, (int4)(int)out_nodata, convert_int4(nd));                                 \
            OT##4 o = convert_##OT##4(k); /* (vstore4 was a call) */                              \
            __global OT *d = dst + b * n + i;                                                     \
            d[0] = o.s0;                                                                          \
            d[1] = o.s1;                                                                          \
            d[2] = o.s2;                                                                          \
            d[3] = o.s3;                                                                          \
            p += plane;                                                                           \
        }                                                                                         \
    }
FUSED_BILINEAR4(u8, uchar, uchar, 0.0, 255.0, to_uint8_value)
FUSED_BILINEAR4(u16, ushort, ushort, 0.0, 65535.0, to_uint16_value)
FUSED_BILINEAR4(i16, short, short, -32768.0, 32767.0, to_int16_value)
#define fused_nodata_u8 to_uint8_value /* the output's nodata, as its type's rule writes it */
#define fused_nodata_u16 to_uint16_value
#define fused_nodata_i16 to_int16_value


/* Whether a uniform run maps outside the image whatever its pixels' heights: its pixels'
 * coordinates are sum_l w_l(t) (a_l + ax b_l), linear in ax (extremes at the run's ends) and,
 * for the heights of the tile (t in [0, K - 1]: its DEM range, dem_range), within
 * Lebesgue's constant (1, 1.25, 1.63, 2.21 for K = 2..5 equispaced levels) times the half
 * range of the node values from their middle: taken as 3, and a pixel of margin. Such a run is
 * all nodata (NaN heights give nodata too): the same bytes without its DEM samples. */
ALWAYS_INLINE int fused_run_outside(const double4 *q, int levels, double ax0, double ax1,
                                    int img_lines, int img_samples) {
    double lmin = INFINITY, lmax = -INFINITY, smin = INFINITY, smax = -INFINITY;
    for (int l = 0; l < levels; l++) {
        double l0 = q[l].s0 + ax0 * q[l].s1, l1 = q[l].s0 + ax1 * q[l].s1;
        double s0 = q[l].s2 + ax0 * q[l].s3, s1 = q[l].s2 + ax1 * q[l].s3;
        /* (comparisons, not fmin/fmax: PoCL calls its library for those; a NaN node leaves
         * the bounds as they were, and a pixel that uses it is nodata anyway) */
        lmin = l0 < lmin ? l0 : lmin;
        lmin = l1 < lmin ? l1 : lmin;
        lmax = l0 > lmax ? l0 : lmax;
        lmax = l1 > lmax ? l1 : lmax;
        smin = s0 < smin ? s0 : smin;
        smin = s1 < smin ? s1 : smin;
        smax = s0 > smax ? s0 : smax;
        smax = s1 > smax ? s1 : smax;
    }
    double lc = 0.5 * (lmin + lmax), lr = 1.5 * (lmax - lmin) + 1.0;
    double sc = 0.5 * (smin + smax), sr = 1.5 * (smax - smin) + 1.0;
    /* (all nodes NaN: the bounds infinite, the middle NaN, every comparison false) */
    return lc + lr < -0.5 || lc - lr > img_lines - 0.5 || sc + sr < -0.5 ||
           sc - sr > img_samples - 0.5;
}
#define FUSED_NODATA_1(SFX, a, b) fused_nodata_##SFX(a, b)
#define FUSED_NODATA_0(SFX, a, b) ((float)(a)) /* float32 output: the value as is */

/* FUSED_RUN4(SFX, FAST, OT): the uniform run of FUSED_KERNEL (x0 .. x1 - 1, FUSED_RUN pixels in
 * coarse cell (ciy, ix) and grid cell (giy, jx)), four pixels at a time: heights and coordinates
 * in double4; the resampling in double4 on the fast path (FAST: an integer source, bilinear),
 * else resample_at lane by lane */
#define FUSED_RUN4(SFX, FAST, OT)                                                                 \
    {                                                                                             \
        int k = ciy * g_cols + ix;                                                                \
        double2 dr = fused_row(g_drow + k, g_cols, cay), dc = fused_row(g_dcol + k, g_cols, cay); \
        double2 de = has_geoid ? fused_row(g_geoid + k, g_cols, cay) : (double2)0.0;             \
        double4 q[5];                                                                             \
        for (int l = 0; l < levels; l++)                                                          \
            q[l] = fused_grid_row(grid + 2 * ((l * gy + giy) * gx + jx), gx, gay);                \
        if (fused_run_outside(q, levels, x0 * ginv - jx, (x1 - 1) * ginv - jx, img_lines,         \
                              img_samples)) {                                                     \
            OT o = FUSED_NODATA_##FAST(SFX, dst_nodata, out_nodata);                              \
            for (int b = 0; b < bands; b++)                                                       \
                for (int x = x0; x < x1; x++) out[b * n + (size_t)y * (size_t)width + x] = o;    \
            return;                                                                               \
        }                                                                                         \
        for (int x = x0; x < x1; x += 4) {                                                        \
            double4 px = (double)x + (double4)(0.0, 1.0, 2.0, 3.0);                               \
            double4 cax = px * cinv - (double)ix;                                                 \
            double4 h = fused_dem4(dem, dem_rows, dem_cols, dr.x + cax * dr.y,                    \
                                   dc.x + cax * dc.y);                                            \
            if (has_geoid) h = h + (de.x + cax * de.y);                                           \
            double4 gax = px * ginv - (double)jx, w[5];                                           \
            lagrange_weights4(levels, (h - h0) * idh, w);                                         \
            double4 line = 0.0, sample = 0.0; /* NaN where h is */                                \
            for (int l = 0; l < levels; l++) {                                                    \
                line += w[l] * (q[l].s0 + gax * q[l].s1);                                         \
                sample += w[l] * (q[l].s2 + gax * q[l].s3);                                       \
            }                                                                                     \
            size_t i = (size_t)y * (size_t)width + x;                                             \
            if (FAST && fast) {                                                                   \
                FUSED_FAST4_##FAST(SFX, src, bands, src_rows, src_cols, row0, col0, img_lines,    \
                                   img_samples, line, sample, out, n, i, has_src_nodata,        \
                                   src_nodata, dst_nodata, out_nodata);                           \
            } else {                                                                              \
                double ll[4] = {line.s0, line.s1, line.s2, line.s3};                              \
                double ss[4] = {sample.s0, sample.s1, sample.s2, sample.s3};                      \
                for (int j = 0; j < 4; j++)                                                       \
                    resample_at_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,      \
                                      img_samples, ll[j], ss[j], out, n, i + j, method,           \
                                      src_nodata, has_src_nodata, dst_nodata, out_nodata);        \
            }                                                                                     \
        }                                                                                         \
    }
#define FUSED_FAST4_1(SFX, ...) fused_bilinear4_##SFX(__VA_ARGS__)
#define FUSED_FAST4_0(SFX, ...) /* FAST = 0: never */
#define FUSED_FAST_1(SFX, ...) fused_bilinear_##SFX(__VA_ARGS__)
#define FUSED_FAST_0(SFX, ...)

/* FAST: the source is an integer type (its bilinear tiles take fused_bilinear);
 * has_geoid = 0: the geoid grid is all zeros and not read */
#define FUSED_KERNEL(NAME, SFX, ST, OT, FAST)                                                     \
    __kernel void NAME(__global OT *out, int width, int height, GROUND_ARGS, GRID_ARGS,           \
                       __global const ST *src, int bands, int src_rows, int src_cols, int row0,   \
                       int col0, int img_lines, int img_samples, int method, float src_nodata,    \
                       int has_src_nodata, float dst_nodata, double out_nodata, int has_geoid) {  \
        int runs = (width + FUSED_RUN - 1) / FUSED_RUN;                                           \
        int wi = get_global_id(0);                                                                \
        if (wi >= runs * height) return;                                                          \
        int y = wi / runs; /* once per run */                                                     \
        int x0 = (wi - y * runs) * FUSED_RUN;                                                     \
        int x1 = x0 + FUSED_RUN < width ? x0 + FUSED_RUN : width;                                 \
        size_t n = (size_t)width * (size_t)height;                                                \
        const double py = (double)y, cinv = 1.0 / g_step, ginv = 1.0 / gstep;                     \
        const double idh = levels > 1 ? 1.0 / dh : 0.0;                                           \
        const int fast = FAST && method == 1;                                                     \
        /* the row's cells and weights: the coarse grids' and the 3-D grid's */                   \
        double cfy = py * cinv, gfy = py * ginv;                                                  \
        int ciy = CLAMPI(FLOOR_NONNEG(cfy), 0, g_rows - 2);                                       \
        int giy = CLAMPI(FLOOR_NONNEG(gfy), 0, gy - 2);                                           \
        double cay = cfy - ciy, gay = gfy - giy;                                                  \
        int ix = CLAMPI(FLOOR_NONNEG(x0 * cinv), 0, g_cols - 2);                                  \
        int jx = CLAMPI(FLOOR_NONNEG(x0 * ginv), 0, gx - 2);                                      \
        if (!bicubic && x1 - x0 == FUSED_RUN &&                                                   \
            ix == CLAMPI(FLOOR_NONNEG((x1 - 1) * cinv), 0, g_cols - 2) &&                         \
            jx == CLAMPI(FLOOR_NONNEG((x1 - 1) * ginv), 0, gx - 2)) {                             \
            FUSED_RUN4(SFX, FAST, OT)                                                             \
            return;                                                                               \
        }                                                                                         \
        int cix = -1, gix = -1; /* the cells whose values are held */                             \
        double2 dr = 0.0, dc = 0.0, de = 0.0;                                                     \
        double4 q[5];                                                                             \
        for (int x = x0; x < x1; x++) {                                                           \
            double px = (double)x;                                                                \
            double cfx = px * cinv;                                                               \
            ix = CLAMPI(FLOOR_NONNEG(cfx), 0, g_cols - 2);                                        \
            if (ix != cix) {                                                                      \
                cix = ix;                                                                         \
                int k = ciy * g_cols + ix;                                                        \
                dr = fused_row(g_drow + k, g_cols, cay);                                          \
                dc = fused_row(g_dcol + k, g_cols, cay);                                          \
                if (has_geoid) de = fused_row(g_geoid + k, g_cols, cay);                          \
            }                                                                                     \
            double cax = cfx - ix;                                                                \
            double h = dem_sample(dem, dem_rows, dem_cols, dr.x + cax * dr.y,                     \
                                  dc.x + cax * dc.y, bicubic);                                    \
            if (has_geoid) h = h + (de.x + cax * de.y);                                           \
            double line = NAN, sample = NAN;                                                      \
            if (IS_NUM(h)) {                                                                      \
                double gfx = px * ginv;                                                           \
                jx = CLAMPI(FLOOR_NONNEG(gfx), 0, gx - 2);                                        \
                if (jx != gix) {                                                                  \
                    gix = jx;                                                                     \
                    for (int l = 0; l < levels; l++)                                              \
                        q[l] = fused_grid_row(grid + 2 * ((l * gy + giy) * gx + jx), gx, gay);    \
                }                                                                                 \
                double gax = gfx - jx, w[5];                                                      \
                lagrange_weights(levels, (h - h0) * idh, w);                                      \
                line = 0.0;                                                                       \
                sample = 0.0;                                                                     \
                for (int l = 0; l < levels; l++) {                                                \
                    line += w[l] * (q[l].s0 + gax * q[l].s1);                                     \
                    sample += w[l] * (q[l].s2 + gax * q[l].s3);                                   \
                }                                                                                 \
            }                                                                                     \
            size_t i = (size_t)y * (size_t)width + x;                                             \
            if (FAST && fast)                                                                     \
                FUSED_FAST_##FAST(SFX, src, bands, src_rows, src_cols, row0, col0, img_lines,     \
                                  img_samples, line, sample, out, n, i, has_src_nodata,         \
                                  src_nodata, dst_nodata, out_nodata);                            \
            else                                                                                  \
                resample_at_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,          \
                                  img_samples, line, sample, out, n, i, method, src_nodata,       \
                                  has_src_nodata, dst_nodata, out_nodata);                        \
        }                                                                                         \
    }
FUSED_KERNEL(fused_grid_uint8, u8, uchar, uchar, 1)
FUSED_KERNEL(fused_grid_uint16, u16, ushort, ushort, 1)
FUSED_KERNEL(fused_grid_int16, i16, short, short, 1)
FUSED_KERNEL(fused_grid_float32, f32, float, float, 0)
