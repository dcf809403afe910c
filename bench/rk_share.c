/* Kernel share of the compiled Runge-Kutta loop, measured inside the run.
 *
 * Built by bench/bench_rk.py with the project's compiler flags against the template
 * codegen/templates/rk.c and one variant's generated kernel source.  It integrates
 * from the state and parameters in the given files and times every call of the kernel's
 * rhs with the CPU's time-stamp counter (clock_gettime where there is none); the cost
 * of an empty timed call is measured and subtracted.  Prints one JSON line.
 *
 * usage: rk_share Y.bin P.bin N_STATES N_PARAMS N_PREPARED METHOD T0 T_END N_OUT ROUNDS
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "rk.h"

void ep_prepare(const double *p, double *q);
void ep_rhs(double t, const double *y, const double *p, const double *q, double *dy);

#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
static inline unsigned long long ticks(void) { return __rdtsc(); }
#else
static inline unsigned long long ticks(void)
{
    struct timespec a;
    clock_gettime(CLOCK_MONOTONIC, &a);
    return (unsigned long long)a.tv_sec * 1000000000ULL + (unsigned long long)a.tv_nsec;
}
#endif

static unsigned long long kernel_ticks = 0;

static void timed_rhs(double t, const double *y, const double *p, const double *q, double *dy)
{
    unsigned long long a = ticks();
    ep_rhs(t, y, p, q, dy);
    kernel_ticks += ticks() - a;
}

static void empty(double t, const double *y, const double *p, const double *q, double *dy)
{
    (void)t; (void)y; (void)p; (void)q; (void)dy;
}

static double *load(const char *path, long n)
{
    double *v = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    FILE *f = fopen(path, "rb");
    if (!f || fread(v, sizeof(double), (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "cannot read %ld doubles from %s\n", n, path);
        exit(2);
    }
    fclose(f);
    return v;
}

int main(int argc, char **argv)
{
    if (argc != 11) {
        fprintf(stderr, "usage: rk_share Y.bin P.bin N_STATES N_PARAMS N_PREPARED METHOD "
                        "T0 T_END N_OUT ROUNDS\n");
        return 2;
    }
    int n = atoi(argv[3]), method = atoi(argv[6]), rounds = atoi(argv[10]);
    long n_p = atol(argv[4]), n_q = atol(argv[5]), n_out = atol(argv[9]);
    double t0 = atof(argv[7]), t_end = atof(argv[8]);
    double *y = load(argv[1], n), *p = load(argv[2], n_p);
    double *q = malloc(sizeof(double) * (size_t)(n_q > 0 ? n_q : 1));
    double *atol_ = malloc(sizeof(double) * (size_t)n);
    double *t_out = malloc(sizeof(double) * (size_t)n_out);
    double *y_out = malloc(sizeof(double) * (size_t)n_out * (size_t)n);
    double *work = malloc(sizeof(double) * ep_rk_work_size(method, n));
    double *dy = malloc(sizeof(double) * (size_t)n);
    for (int i = 0; i < n; i++) atol_[i] = 1e-9;
    for (long i = 0; i < n_out; i++) t_out[i] = t0 + (t_end - t0) * (double)(i + 1) / (double)n_out;
    ep_prepare(p, q);

    /* cost of one timed call of an empty function: the timing's own overhead */
    unsigned long long overhead = ~0ULL;
    for (int r = 0; r < 20; r++) {
        kernel_ticks = 0;
        for (int i = 0; i < 10000; i++) {
            unsigned long long a = ticks();
            empty(0.0, y, p, q, dy);
            kernel_ticks += ticks() - a;
        }
        if (kernel_ticks < overhead) overhead = kernel_ticks;
    }
    double per_call_overhead = (double)overhead / 10000.0;

    double best_share = 0.0, best_wall = 1e300;
    long nfev = 0, written = 0;
    int status = 0;
    for (int r = 0; r < rounds; r++) {
        ep_rk s;
        struct timespec a, b;
        kernel_ticks = 0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        unsigned long long c0 = ticks();
        ep_rk_init(&s, method, n, t0, y, p, q, timed_rhs, 1e-6, atol_, 0.0, 0.0, work);
        status = ep_rk_advance(&s, timed_rhs, p, q, t_end, t_out, n_out, y_out, &written,
                               1000000000L);
        unsigned long long c1 = ticks();
        clock_gettime(CLOCK_MONOTONIC, &b);
        double wall = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
        double total = (double)(c1 - c0) - per_call_overhead * (double)s.nfev;
        double share = ((double)kernel_ticks - per_call_overhead * (double)s.nfev) / total;
        nfev = s.nfev;
        if (wall < best_wall) {
            best_wall = wall;
            best_share = share;
        }
    }
    unsigned long long h = 1469598103934665603ULL;       /* FNV-1a of the recorded states */
    const unsigned char *bytes = (const unsigned char *)y_out;
    for (size_t i = 0; i < sizeof(double) * (size_t)written * (size_t)n; i++) {
        h ^= bytes[i];
        h *= 1099511628211ULL;
    }
    printf("{\"status\": %d, \"written\": %ld, \"nfev\": %ld, \"wall_s\": %.6f, "
           "\"kernel_share\": %.4f, \"timing_overhead_ticks\": %.1f, \"checksum\": \"%016llx\", "
           "\"end\": [%.17g, %.17g]}\n",
           status, written, nfev, best_wall, best_share, per_call_overhead, h,
           written ? y_out[(size_t)(written - 1) * (size_t)n] : 0.0,
           written ? y_out[(size_t)(written - 1) * (size_t)n + 1] : 0.0);
    return 0;
}
