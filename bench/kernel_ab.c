/* One variant's kernel compiled with several flag sets, timed side by side in one
 * process (round robin, best of the rounds) and compared bit for bit with the first set.
 *
 * Built by bench/bench_flags.py: each flag set's object has its symbols renamed to
 * s<k>_rhs, s<k>_jac, s<k>_prepare (-D on the compile line); NSETS, NSTATES, NNZ and
 * NPREP are defined on this file's compile line.  Prints one JSON line per flag set.
 *
 * usage: kernel_ab Y.bin P.bin N_PARAMS
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void (*fn_t)(double, const double *, const double *, const double *, double *);
typedef void (*prep_t)(const double *, double *);

#define DECL(k) /* weak: the sets not linked in stay NULL */                                 \
    __attribute__((weak)) void s##k##_rhs(double, const double *, const double *, const double *, double *); \
    __attribute__((weak)) void s##k##_jac(double, const double *, const double *, const double *, double *); \
    __attribute__((weak)) void s##k##_prepare(const double *, double *);
DECL(0) DECL(1) DECL(2) DECL(3) DECL(4) DECL(5)
static fn_t RHS[6] = {s0_rhs, s1_rhs, s2_rhs, s3_rhs, s4_rhs, s5_rhs};
static fn_t JAC[6] = {s0_jac, s1_jac, s2_jac, s3_jac, s4_jac, s5_jac};
static prep_t PREP[6] = {s0_prepare, s1_prepare, s2_prepare, s3_prepare, s4_prepare, s5_prepare};

static double now(void)
{
    struct timespec a;
    clock_gettime(CLOCK_MONOTONIC, &a);
    return (double)a.tv_sec + 1e-9 * (double)a.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc != 4) return 2;
    long n_p = atol(argv[3]);
    double y[NSTATES], dy[NSTATES], dy0[NSTATES], *jv = malloc(8 * (NNZ + 1)),
           *jv0 = malloc(8 * (NNZ + 1)), *p = malloc(8 * (size_t)n_p), yy[NSTATES];
    static double q[NSETS][NPREP + 1];
    FILE *f = fopen(argv[1], "rb");
    if (!f || fread(y, 8, NSTATES, f) != NSTATES) return 3;
    fclose(f);
    f = fopen(argv[2], "rb");
    if (!f || fread(p, 8, (size_t)n_p, f) != (size_t)n_p) return 3;
    fclose(f);
    long differ[NSETS] = {0};
    for (int k = 0; k < NSETS; k++) PREP[k](p, q[k]);
    for (int s = 0; s < 300; s++) {          /* states along a line through the seeded one */
        for (int i = 0; i < NSTATES; i++)
            yy[i] = y[i] * (1.0 + 1e-3 * ((s * 7 + i * 13) % 17 - 8)) + (i < NSTATES / 2 ? s * 3.7 : 0.0);
        RHS[0](0.1, yy, p, q[0], dy0);
        JAC[0](0.1, yy, p, q[0], jv0);
        for (int k = 1; k < NSETS; k++) {
            RHS[k](0.1, yy, p, q[k], dy);
            JAC[k](0.1, yy, p, q[k], jv);
            differ[k] += memcmp(dy, dy0, sizeof dy) != 0 || memcmp(jv, jv0, 8 * NNZ) != 0;
        }
    }
    double best_r[NSETS], best_j[NSETS];
    for (int k = 0; k < NSETS; k++) best_r[k] = best_j[k] = 1e300;
    const int calls = 200;
    for (int round = 0; round < 500; round++)
        for (int k = 0; k < NSETS; k++) {
            double a = now();
            for (int i = 0; i < calls; i++) RHS[k](0.1, y, p, q[k], dy);
            double b = now();
            for (int i = 0; i < calls; i++) JAC[k](0.1, y, p, q[k], jv);
            double c = now();
            if (b - a < best_r[k]) best_r[k] = b - a;
            if (c - b < best_j[k]) best_j[k] = c - b;
        }
    for (int k = 0; k < NSETS; k++)
        printf("{\"set\": %d, \"rhs_us\": %.4f, \"jac_us\": %.4f, \"states_differing\": %ld}\n", k,
               best_r[k] / calls * 1e6, best_j[k] / calls * 1e6, differ[k]);
    return 0;
}
