/* epicycle support functions for generated kernels (part of the codegen templates).
 * Each function is the C twin of a named function in epicycle/model/symbols.py; the
 * tests compare both. */
#ifndef EPICYCLE_SUPPORT_H
#define EPICYCLE_SUPPORT_H
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Hertz contact max(d, 0)^1.5 and sqrt(max(d, 0)) (its derivative / 1.5). */
static inline double ep_hertz15(double d) { return d > 0.0 ? d * sqrt(d) : 0.0; }
static inline double ep_hertz15_d(double d) { return d > 0.0 ? sqrt(d) : 0.0; }

/* u wrapped into [0, 2 pi): the value of fmod(u, 2 pi) (+ 2 pi when negative), bit for
 * bit but for the sign of a zero, at a tenth of its cost for |u| ~ 1e3 (glibc's fmod
 * divides bit by bit).  floor(u / 2 pi) is the quotient or one above it (the division
 * rounds, never below an integer); fma() forms u - q 2 pi with one rounding, which is
 * exact for the true quotient (the remainder is representable) and, one above, exact
 * by Sterbenz's lemma, so that adding 2 pi back restores the remainder exactly.
 * Checked against fmod on 4.4e7 arguments (huge, negative, next to multiples of 2 pi):
 * tests/test_codegen.py::test_wrap_matches_fmod. */
static inline double ep_wrap(double u) {
    const double two_pi = 2.0 * M_PI;
    double r = fma(-floor(u / two_pi), two_pi, u);
    return r < 0.0 ? r + two_pi : r;
}

/* Tukey spall profile over [0, width] of the wrapped angle u, taper ratio in [0, 1]. */
static inline double ep_spall(double u, double width, double taper) {
    double w = ep_wrap(u), x, half;
    if (w > width || width <= 0.0) return 0.0;
    if (taper <= 0.0) return 1.0;
    x = w / width;
    half = 0.5 * taper;
    if (x < half) return 0.5 * (1.0 - cos(M_PI * x / half));
    if (x > 1.0 - half) return 0.5 * (1.0 - cos(M_PI * (1.0 - x) / half));
    return 1.0;
}

static inline double ep_spall_d(double u, double width, double taper) {
    double w = ep_wrap(u), x, half;
    if (w > width || width <= 0.0 || taper <= 0.0) return 0.0;
    x = w / width;
    half = 0.5 * taper;
    if (x < half) return 0.5 * M_PI / (half * width) * sin(M_PI * x / half);
    if (x > 1.0 - half) return -0.5 * M_PI / (half * width) * sin(M_PI * (1.0 - x) / half);
    return 0.0;
}

/* Periodic Catmull-Rom interpolation of tab[0..n-1] (uniform on [0, 1)) at s. */
static inline void ep_table_locate(double s, int n, int *i, double *f) {
    if (!isfinite(s)) { *i = 0; *f = NAN; return; }  /* a diverged state: NaN, never an
                                                        out-of-range index */
    double x = (s - floor(s)) * n;
    int k = (int)floor(x);
    *f = x - k;
    if (k >= n || k < 0) { k = 0; *f = 0.0; }
    *i = k;
}

static inline double ep_table(double s, const double *tab, int n) {
    int i; double f, p0, p1, p2, p3;
    ep_table_locate(s, n, &i, &f);
    p0 = tab[(i + n - 1) % n]; p1 = tab[i]; p2 = tab[(i + 1) % n]; p3 = tab[(i + 2) % n];
    return 0.5 * ((2.0 * p1) + (-p0 + p2) * f + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * f * f
                  + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * f * f * f);
}

static inline double ep_table_d(double s, const double *tab, int n) {
    int i; double f, p0, p1, p2, p3;
    ep_table_locate(s, n, &i, &f);
    p0 = tab[(i + n - 1) % n]; p1 = tab[i]; p2 = tab[(i + 1) % n]; p3 = tab[(i + 2) % n];
    return 0.5 * n * ((-p0 + p2) + 2.0 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * f
                      + 3.0 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * f * f);
}

#endif
