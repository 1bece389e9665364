/* DEM sampling in the DEM's own grid: bilinear and bicubic (Keys, a = -0.5), nodata-aware.
 * numpy twin: orthorect.engine.reference_ortho.dem_sample. The DEM window is float32 with NaN for
 * nodata; (row, col) are fractional cell coordinates, 0 at the centre of the first cell.
 * The geoid, when given, is added on the host to the coarse grid the kernels interpolate. */
#include "common.h"

ALWAYS_INLINE double dem_bilinear(__global const float *z, int rows, int cols, double row, double col) {
    if (!(row >= 0.0 && col >= 0.0 && row <= rows - 1 && col <= cols - 1)) return NAN;
    int r = CLAMPI(FLOOR_NONNEG(row), 0, rows - 2);
    int c = CLAMPI(FLOOR_NONNEG(col), 0, cols - 2);
    double fr = row - r, fc = col - c;
    __global const float *p = z + r * cols + c;
    double v = ((double)p[0] * (1.0 - fc) + (double)p[1] * fc) * (1.0 - fr) +
               ((double)p[cols] * (1.0 - fc) + (double)p[cols + 1] * fc) * fr;
    return v; /* NaN propagates from any nodata corner */
}

ALWAYS_INLINE double keys_weight(double x) {
    const double a = -0.5;
    x = x < 0.0 ? -x : x; /* fabs, which PoCL leaves as a call */
    if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
    if (x < 2.0) return ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a;
    return 0.0;
}

/* bicubic; falls back to bilinear in the outermost cells where 4x4 support is missing */
ALWAYS_INLINE double dem_bicubic(__global const float *z, int rows, int cols, double row, double col) {
    if (!(row >= 0.0 && col >= 0.0 && row <= rows - 1 && col <= cols - 1)) return NAN;
    int r = FLOOR_NONNEG(row), c = FLOOR_NONNEG(col); /* row, col >= 0 here */
    if (r < 1 || c < 1 || r > rows - 3 || c > cols - 3) return dem_bilinear(z, rows, cols, row, col);
    double fr = row - r, fc = col - c;
    double wr[4], wc[4];
    for (int i = 0; i < 4; i++) {
        wr[i] = keys_weight(fr - (i - 1));
        wc[i] = keys_weight(fc - (i - 1));
    }
    double v = 0.0;
    for (int i = 0; i < 4; i++) {
        __global const float *p = z + (r - 1 + i) * cols + (c - 1);
        double acc = 0.0;
        for (int j = 0; j < 4; j++) acc += wc[j] * (double)p[j];
        v += wr[i] * acc;
    }
    return v;
}

ALWAYS_INLINE double dem_sample(__global const float *z, int rows, int cols, double row, double col,
                         int bicubic) {
    return bicubic ? dem_bicubic(z, rows, cols, row, col) : dem_bilinear(z, rows, cols, row, col);
}
