/* Image resampling at fractional (line, sample): nearest, bilinear, bicubic (Keys cubic
 * convolution, a = -0.5, 4x4) and Lanczos-3 (6x6, sinc(x) sinc(x/3), weights normalised to 1).
 * numpy twin: orthorect.engine.reference.resample; host wrapper: orthorect.engine.resample.
 *
 * Coordinates are full-image (line, sample), 0-based, integers at pixel centres. A point is inside
 * the image when -0.5 <= line <= img_lines - 0.5 (same for samples); outside, or NaN, gives
 * dst_nodata in every band. Neighbours beyond the image edge are clamped to the edge pixel, then
 * to the window [row0, row0 + src_rows) x [col0, col0 + src_cols) that `src` holds (the host
 * checks that the window covers the support, so the second clamp is a safety net only).
 * Along an axis whose fraction x - floor(x) is 0 only the centre tap is used (every kernel here
 * is interpolating: the other taps have weight 0); otherwise every tap of the support is. A used
 * tap that is a source nodata pixel makes that band's result dst_nodata. Weights and sums are
 * double, summed along samples then along lines.
 *
 * Speed (PoCL on CPUs): the helpers are always inlined with the tap counts as constants, and the
 * hot path avoids calls to floor, clamp, fabs and isnan, which PoCL leaves as function calls. */
#include "common.h"

#define RESAMPLE_MAX_TAPS 6
#define RESAMPLE_INLINE inline __attribute__((always_inline))
#define RESAMPLE_CLAMP(x, lo, hi) ((x) < (lo) ? (lo) : ((x) > (hi) ? (hi) : (x)))

/* floor(x) for |x| < 2^31 (coordinates inside the image) */
RESAMPLE_INLINE double resample_floor(double x) {
    double t = (double)(int)x;
    return t > x ? t - 1.0 : t;
}

/* Keys cubic convolution, a = -0.5, for 0 <= x < 1 and for 1 <= x < 2 */
RESAMPLE_INLINE double resample_keys_near(double x) {
    const double a = -0.5;
    return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
}

RESAMPLE_INLINE double resample_keys_far(double x) {
    const double a = -0.5;
    return ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a;
}

/* The taps of one axis at coordinate x for methods 1-3 (nt taps, `before` of them before
 * floor(x)): window indices idx[] and weights w[]. Returns 1 when the fraction is 0: then the
 * weight is exactly 1 on the centre tap (index `before`) and 0 elsewhere, and only that tap is
 * used. */
RESAMPLE_INLINE int resample_taps(double x, const int method, const int nt, const int before,
                                  int img_n, int win0, int win_n, int *idx, double *w) {
    double fl = resample_floor(x);
    double f = x - fl;
    if (f >= 1.0) { /* x in (-2^-54, 0): x - floor(x) rounds to 1 */
        fl += 1.0;
        f = 0.0;
    }
    int i0 = (int)fl;
    for (int k = 0; k < nt; k++) {
        int t = RESAMPLE_CLAMP(i0 + k - before, 0, img_n - 1) - win0;
        idx[k] = RESAMPLE_CLAMP(t, 0, win_n - 1);
    }
    if (f == 0.0) {
        for (int k = 0; k < nt; k++) w[k] = k == before ? 1.0 : 0.0;
        return 1;
    }
    if (method == 1) {
        w[0] = 1.0 - f;
        w[1] = f;
    } else if (method == 2) { /* distances 1 + f, f, 1 - f, 2 - f */
        w[0] = resample_keys_far(1.0 + f);
        w[1] = resample_keys_near(f);
        w[2] = resample_keys_near(1.0 - f);
        w[3] = resample_keys_far(2.0 - f);
    } else {
        /* sinc(d) sinc(d / 3) at d = f - m, m = -2..3 (nt = 6, before = 2). Four sines per axis:
         * sin(pi d) = (-1)^m sin(pi f), and with t = pi f / 3, sin(pi d / 3) = sin(t - m pi / 3)
         * from sin t and cos t, except for m = 1, which cancels as f -> 1 and is done directly.
         * For m = 0, d = f may be tiny or denormal: Taylor series. */
        const double c3 = 0.5, r3 = 0.86602540378443864676; /* cos, sin of pi / 3 */
        double s = sinpi(f), st = sinpi(f / 3.0), ct = cospi(f / 3.0);
        double s3[6] = {-c3 * st + r3 * ct, c3 * st + r3 * ct, st, sinpi((f - 1.0) / 3.0),
                        -c3 * st - r3 * ct, -st};
        double sum = 0.0;
        for (int k = 0; k < 6; k++) {
            int m = k - 2;
            double d = f - (double)m;
            double sinc_d, sinc_d3;
            if (m == 0) {
                double pf = M_PI * f, pf3 = pf / 3.0;
                sinc_d = f < 1e-4 ? 1.0 - pf * pf / 6.0 : s / pf;
                sinc_d3 = f < 3e-4 ? 1.0 - pf3 * pf3 / 6.0 : st / pf3;
            } else {
                sinc_d = ((m & 1) ? -s : s) / (M_PI * d);
                sinc_d3 = s3[k] / (M_PI * d / 3.0);
            }
            w[k] = sinc_d * sinc_d3;
            sum += w[k];
        }
        for (int k = 0; k < nt; k++) w[k] /= sum;
    }
    return 0;
}

RESAMPLE_INLINE int resample_is_nodata(float v, float nodata, int nodata_nan) {
    return v == nodata || (nodata_nan && v != v);
}

/* The resampled float32 values in the output's integer type, as orthorect.engine.resample.to_dtype
 * does on the host: NaN and values equal to nodata -> nodata, else rounded to nearest with ties
 * to even (rint) and clamped to the type's range. Runs on the device so that only the typed block
 * comes back (1/4 of the bytes for uint8) and the conversion uses every core. Written without
 * rint/fmin/fmax, which PoCL leaves as function calls (measured 3.3 ns/px with them): floor by
 * truncation and a correction, then the tie (x + 0.5 an integer) sent to the even one.
 * NAME##_value is the rule for one value (also used by the fused pass, fused.cl). */
#define TO_INT(NAME, T, LO, HI)                                                            \
    RESAMPLE_INLINE T NAME##_value(float v, double nodata) {                               \
        double x = (double)v;                                                              \
        if (x != x || x == nodata) return (T)nodata;                                       \
        long k;                                                                            \
        if (x <= LO) {                                                                     \
            k = (long)LO;                                                                  \
        } else if (x >= HI) {                                                              \
            k = (long)HI;                                                                  \
        } else {                                                                           \
            double f = x + 0.5; /* exact: x is a float32 value */                          \
            k = (long)f;                                                                   \
            if ((double)k > f) k -= 1;            /* floor of a negative f */              \
            if ((double)k == f && (k & 1)) k -= 1; /* a tie: the even neighbour */         \
        }                                                                                  \
        return (T)k;                                                                       \
    }                                                                                      \
    __kernel void NAME(__global const float *v, __global T *out, int n, double nodata) {  \
        int i = get_global_id(0);                                                          \
        if (i >= n) return;                                                                \
        out[i] = NAME##_value(v[i], nodata);                                               \
    }
TO_INT(to_uint8, uchar, 0.0, 255.0)
TO_INT(to_int8, char, -128.0, 127.0)
TO_INT(to_uint16, ushort, 0.0, 65535.0)
TO_INT(to_int16, short, -32768.0, 32767.0)
TO_INT(to_uint32, uint, 0.0, 4294967295.0)
TO_INT(to_int32, int, -2147483648.0, 2147483647.0)

/* float32 output: the value as is */
#define RESAMPLE_AS_FLOAT(v, nodata) (v)

/* RESAMPLE_AT(SFX, ST, OT, CONV) defines resample_at_SFX: every band of one point at (line,
 * sample) from a source window of type ST (each tap read as float32, exact for 8- and 16-bit
 * integers), stored as CONV(float32 value, out_nodata) of type OT at dst[b * n + i]. The `resample`
 * kernel is the (float, float) instance; the fused pass (fused.cl) reads the image's own type and
 * writes the output type, with the same arithmetic, so the same values. Methods 1-3: nt x nt taps,
 * method, nt and before constants after inlining. */
#define RESAMPLE_AT(SFX, ST, OT, CONV)                                                           \
    RESAMPLE_INLINE void resample_point_##SFX(                                                   \
        __global const ST *src, int bands, int src_rows, int src_cols, int row0, int col0,       \
        int img_lines, int img_samples, double line, double sample, __global OT *dst, size_t n,  \
        size_t i, const int method, const int nt, const int before, float src_nodata,           \
        int has_src_nodata, float dst_nodata, double out_nodata) {                               \
        int ri[RESAMPLE_MAX_TAPS], ci[RESAMPLE_MAX_TAPS];                                        \
        double wr[RESAMPLE_MAX_TAPS], wc[RESAMPLE_MAX_TAPS];                                     \
        int lint = resample_taps(line, method, nt, before, img_lines, row0, src_rows, ri, wr);   \
        int sint =                                                                               \
            resample_taps(sample, method, nt, before, img_samples, col0, src_cols, ci, wc);      \
        const int nd_nan = src_nodata != src_nodata;                                             \
        const size_t plane = (size_t)src_rows * (size_t)src_cols;                                \
        for (int b = 0; b < bands; b++) {                                                        \
            __global const ST *p = src + (size_t)b * plane;                                      \
            double acc = 0.0;                                                                    \
            int bad = 0;                                                                         \
            for (int r = 0; r < nt; r++) {                                                       \
                __global const ST *row = p + (size_t)ri[r] * (size_t)src_cols;                   \
                int ur = !lint || r == before;                                                   \
                double racc = 0.0;                                                               \
                for (int c = 0; c < nt; c++) {                                                   \
                    float v = (float)row[ci[c]];                                                 \
                    int used = ur && (!sint || c == before);                                     \
                    bad |= used && has_src_nodata && resample_is_nodata(v, src_nodata, nd_nan);  \
                    racc += used ? wc[c] * (double)v : 0.0; /* unused taps add 0, even NaN */    \
                }                                                                                \
                acc += wr[r] * racc;                                                             \
            }                                                                                    \
            dst[b * n + i] = CONV(bad ? dst_nodata : (float)acc, out_nodata);                    \
        }                                                                                        \
    }                                                                                            \
    RESAMPLE_INLINE void resample_at_##SFX(                                                      \
        __global const ST *src, int bands, int src_rows, int src_cols, int row0, int col0,       \
        int img_lines, int img_samples, double line, double sample, __global OT *dst, size_t n,  \
        size_t i, int method, float src_nodata, int has_src_nodata, float dst_nodata,            \
        double out_nodata) {                                                                     \
        /* NaN fails every comparison, so it is "outside" too */                                 \
        if (!(line >= -0.5 && line <= img_lines - 0.5 && sample >= -0.5 &&                       \
              sample <= img_samples - 0.5)) {                                                    \
            for (int b = 0; b < bands; b++) dst[b * n + i] = CONV(dst_nodata, out_nodata);       \
            return;                                                                              \
        }                                                                                        \
        if (method == 0) {                                                                       \
            int r = (int)(line + 0.5), c = (int)(sample + 0.5); /* floor, as both are >= 0 */    \
            r = RESAMPLE_CLAMP(r, 0, img_lines - 1) - row0;                                      \
            c = RESAMPLE_CLAMP(c, 0, img_samples - 1) - col0;                                    \
            r = RESAMPLE_CLAMP(r, 0, src_rows - 1);                                              \
            c = RESAMPLE_CLAMP(c, 0, src_cols - 1);                                              \
            const int nd_nan = src_nodata != src_nodata;                                         \
            const size_t plane = (size_t)src_rows * (size_t)src_cols;                            \
            __global const ST *p = src + (size_t)r * (size_t)src_cols + c;                       \
            for (int b = 0; b < bands; b++) {                                                    \
                float v = (float)p[b * plane];                                                   \
                int bad = has_src_nodata && resample_is_nodata(v, src_nodata, nd_nan);           \
                dst[b * n + i] = CONV(bad ? dst_nodata : v, out_nodata);                         \
            }                                                                                    \
        } else if (method == 1) {                                                                \
            resample_point_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,          \
                                 img_samples, line, sample, dst, n, i, 1, 2, 0, src_nodata,      \
                                 has_src_nodata, dst_nodata, out_nodata);                        \
        } else if (method == 2) {                                                                \
            resample_point_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,          \
                                 img_samples, line, sample, dst, n, i, 2, 4, 1, src_nodata,      \
                                 has_src_nodata, dst_nodata, out_nodata);                        \
        } else {                                                                                 \
            resample_point_##SFX(src, bands, src_rows, src_cols, row0, col0, img_lines,          \
                                 img_samples, line, sample, dst, n, i, 3, 6, 2, src_nodata,      \
                                 has_src_nodata, dst_nodata, out_nodata);                        \
        }                                                                                        \
    }
RESAMPLE_AT(f32, float, float, RESAMPLE_AS_FLOAT)

/* one work-item per output point: coords (n x 2 doubles, line then sample) -> dst (bands x n) */
__kernel void resample(__global const float *src, int bands, int src_rows, int src_cols, int row0,
                       int col0, int img_lines, int img_samples, __global const double *coords,
                       __global float *dst, int n, int method, float src_nodata,
                       int has_src_nodata, float dst_nodata) {
    size_t i = get_global_id(0);
    if (i >= (size_t)n) return;
    resample_at_f32(src, bands, src_rows, src_cols, row0, col0, img_lines, img_samples,
                    coords[2 * i], coords[2 * i + 1], dst, (size_t)n, i, method, src_nodata,
                    has_src_nodata, dst_nodata, 0.0);
}
