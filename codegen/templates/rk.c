/* Embedded explicit Runge-Kutta integration loop (see rk.h). */
#include <math.h>
#include <string.h>
#include "rk.h"

#define EP_SAFETY 0.9
#define EP_MIN_FACTOR 0.2
#define EP_MAX_FACTOR 10.0
#define EP_MAX_STAGES 6

typedef struct {
    int n_stages, error_order, dense_order;
    double c[EP_MAX_STAGES];
    double a[EP_MAX_STAGES][EP_MAX_STAGES];
    double b[EP_MAX_STAGES];
    double e[EP_MAX_STAGES + 1];                 /* error weights of the n_stages + 1 stages */
    double p[EP_MAX_STAGES + 1][4];              /* dense output: theta^1 .. theta^dense_order */
} ep_tableau;

/* Bogacki & Shampine (1989), Appl. Math. Lett. 2(4) 321-325. */
static const ep_tableau BS23 = {
    3, 2, 3,
    {0.0, 1.0 / 2.0, 3.0 / 4.0},
    {{0.0}, {1.0 / 2.0}, {0.0, 3.0 / 4.0}},
    {2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0},
    {5.0 / 72.0, -1.0 / 12.0, -1.0 / 9.0, 1.0 / 8.0},
    {{1.0, -4.0 / 3.0, 5.0 / 9.0}, {0.0, 1.0, -2.0 / 3.0}, {0.0, 4.0 / 3.0, -8.0 / 9.0},
     {0.0, -1.0, 1.0}},
};

/* Dormand & Prince (1980), J. Comput. Appl. Math. 6(1) 19-26; dense output of
 * Shampine (1986), Math. Comp. 46(173) 135-150. */
static const ep_tableau DOPRI5 = {
    6, 4, 4,
    {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0},
    {{0.0},
     {1.0 / 5.0},
     {3.0 / 40.0, 9.0 / 40.0},
     {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0},
     {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0},
     {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0}},
    {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0},
    {-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0, -22.0 / 525.0,
     1.0 / 40.0},
    {{1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0,
      -12715105075.0 / 11282082432.0},
     {0.0, 0.0, 0.0, 0.0},
     {0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0,
      87487479700.0 / 32700410799.0},
     {0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0,
      -10690763975.0 / 1880347072.0},
     {0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0,
      701980252875.0 / 199316789632.0},
     {0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0,
      -1453857185.0 / 822651844.0},
     {0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0}},
};

static const ep_tableau *tableau(int method)
{
    if (method == EP_RK_BS23) return &BS23;
    if (method == EP_RK_DOPRI5) return &DOPRI5;
    return NULL;
}

size_t ep_rk_work_size(int method, int n)
{
    const ep_tableau *tb = tableau(method);
    if (!tb) return 0;
    /* y, f, ynew, ytmp, and n_stages + 1 stages */
    return (size_t)(4 + tb->n_stages + 1) * (size_t)n;
}

/* RMS norm of v / (atol + rtol max(|a|, |b|)) */
static double scaled_norm(int n, const double *v, const double *a, const double *b,
                          double rtol, const double *atol)
{
    double acc = 0.0;
    for (int i = 0; i < n; i++) {
        double m = fabs(a[i]) > fabs(b[i]) ? fabs(a[i]) : fabs(b[i]);
        double r = v[i] / (atol[i] + rtol * m);
        acc += r * r;
    }
    return sqrt(acc / n);
}

int ep_rk_init(ep_rk *s, int method, int n, double t0, const double *y0, const double *p,
               const double *q, ep_rhs_fn f, double rtol, const double *atol, double hmax, double h0,
               double *work)
{
    const ep_tableau *tb = tableau(method);
    if (!tb) return -1;
    s->method = method;
    s->n = n;
    s->n_stages = tb->n_stages;
    s->t = t0;
    s->rtol = rtol;
    s->atol = atol;
    s->hmax = hmax;
    s->y = work;
    s->f = work + n;
    s->ynew = work + 2 * n;
    s->ytmp = work + 3 * n;
    s->k = work + 4 * n;
    s->nfev = 0;
    s->naccept = 0;
    s->nreject = 0;
    memcpy(s->y, y0, sizeof(double) * n);
    f(t0, s->y, p, q, s->f);
    s->nfev++;
    if (h0 > 0.0) {
        s->h = h0;
    } else {
        /* Hairer, Norsett & Wanner I, sec. II.4, "automatic step size control" */
        double d0 = scaled_norm(n, s->y, s->y, s->y, rtol, atol);
        double d1 = scaled_norm(n, s->f, s->y, s->y, rtol, atol);
        double ha = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
        if (hmax > 0.0 && ha > hmax) ha = hmax;
        for (int i = 0; i < n; i++) s->ytmp[i] = s->y[i] + ha * s->f[i];
        f(t0 + ha, s->ytmp, p, q, s->k);
        s->nfev++;
        for (int i = 0; i < n; i++) s->ynew[i] = s->k[i] - s->f[i];
        double d2 = scaled_norm(n, s->ynew, s->y, s->y, rtol, atol) / ha;
        double hb;
        if (d1 <= 1e-15 && d2 <= 1e-15)
            hb = fmax(1e-6, ha * 1e-3);
        else
            hb = pow(0.01 / fmax(d1, d2), 1.0 / (tb->error_order + 1));
        s->h = fmin(100.0 * ha, hb);
    }
    if (hmax > 0.0 && s->h > hmax) s->h = hmax;
    return 0;
}

/* The stages with a nonzero weight among the first m: their scaled weights c = h w[j]
 * and their rows of k, in stage order; returns how many. */
static int weighted_stages(int n, double h, const double *w, int m, const double *k,
                           double *c, const double **kk)
{
    int q = 0;
    for (int j = 0; j < m; j++) {
        if (w[j] == 0.0) continue;
        c[q] = h * w[j];
        kk[q] = k + (size_t)j * n;
        q++;
    }
    return q;
}

/* out = base + h sum_j w[j] k_j over m stages, skipping zero weights.  One pass over the
 * states, the stages summed in their order for each state: the same operations in the
 * same order as one axpy pass per stage (bit-identical), with a fixed-count inner loop
 * per case so that gcc keeps the sum in registers and vectorises over the states. */
#define EP_COMBINE_CASE(Q)                                                          \
    case Q:                                                                         \
        for (int i = 0; i < n; i++) {                                               \
            double acc = base[i];                                                   \
            for (int j = 0; j < Q; j++) acc += c[j] * kk[j][i];                     \
            out[i] = acc;                                                           \
        }                                                                           \
        break;

static void combine(int n, const double *base, double h, const double *w, int m,
                    const double *k, double *out)
{
    double c[EP_MAX_STAGES + 1];
    const double *kk[EP_MAX_STAGES + 1];
    switch (weighted_stages(n, h, w, m, k, c, kk)) {
    EP_COMBINE_CASE(1)
    EP_COMBINE_CASE(2)
    EP_COMBINE_CASE(3)
    EP_COMBINE_CASE(4)
    EP_COMBINE_CASE(5)
    EP_COMBINE_CASE(6)
    EP_COMBINE_CASE(7)
    default:
        memcpy(out, base, sizeof(double) * n);
    }
}

/* scaled_norm of the error estimate h sum_j e[j] k_j, in one pass (each state's
 * estimate summed in stage order from zero, as an axpy pass per stage would store it) */
static double error_norm(int n, double h, const double *e, int m, const double *k,
                         const double *a, const double *b, double rtol, const double *atol)
{
    double c[EP_MAX_STAGES + 1];
    const double *kk[EP_MAX_STAGES + 1];
    const int q = weighted_stages(n, h, e, m, k, c, kk);
    double acc = 0.0;
    for (int i = 0; i < n; i++) {
        double v = 0.0;
        for (int j = 0; j < q; j++) v += c[j] * kk[j][i];
        double mx = fabs(a[i]) > fabs(b[i]) ? fabs(a[i]) : fabs(b[i]);
        double r = v / (atol[i] + rtol * mx);
        acc += r * r;
    }
    return sqrt(acc / n);
}

static void dense(const ep_tableau *tb, int n, const double *y_old, const double *k, double h,
                  double theta, double *out)
{
    double w[EP_MAX_STAGES + 1];
    for (int j = 0; j <= tb->n_stages; j++) {
        double pw = theta, acc = 0.0;
        for (int m = 0; m < tb->dense_order; m++) {
            acc += tb->p[j][m] * pw;
            pw *= theta;
        }
        w[j] = h * acc;
    }
    for (int i = 0; i < n; i++) {
        double acc = y_old[i];
        for (int j = 0; j <= tb->n_stages; j++) acc += w[j] * k[(size_t)j * n + i];
        out[i] = acc;
    }
}

int ep_rk_advance(ep_rk *s, ep_rhs_fn f, const double *p, const double *q, double t_end,
                  const double *t_out, long n_out, double *y_out, long *n_written,
                  long max_steps)
{
    const ep_tableau *tb = tableau(s->method);
    const int n = s->n, S = tb->n_stages;
    const double exponent = -1.0 / (tb->error_order + 1);
    double *k = s->k;
    long j_out = 0, attempts = 0;
    int status = EP_RK_DONE;

    while (j_out < n_out && t_out[j_out] <= s->t) {        /* samples at the current time */
        memcpy(y_out + (size_t)j_out * n, s->y, sizeof(double) * n);
        j_out++;
    }
    while (s->t < t_end) {
        double h = s->h;
        int rejected = 0, nonfinite = 0;
        for (;;) {                                          /* one accepted step */
            double min_step = 10.0 * (nextafter(s->t, INFINITY) - s->t);
            if (s->hmax > 0.0 && h > s->hmax) h = s->hmax;
            if (h < min_step) {
                status = nonfinite ? EP_RK_NONFINITE : EP_RK_STEP_TOO_SMALL;
                goto out;
            }
            if (attempts >= max_steps) {
                status = EP_RK_MAX_STEPS;
                goto out;
            }
            attempts++;
            double t_new = s->t + h;
            if (t_new >= t_end) {
                t_new = t_end;
                h = t_end - s->t;
            }
            memcpy(k, s->f, sizeof(double) * n);
            for (int st = 1; st < S; st++) {
                combine(n, s->y, h, tb->a[st], st, k, s->ytmp);
                f(s->t + tb->c[st] * h, s->ytmp, p, q, k + (size_t)st * n);
            }
            combine(n, s->y, h, tb->b, S, k, s->ynew);
            f(t_new, s->ynew, p, q, k + (size_t)S * n);       /* first same as last */
            s->nfev += S;
            double err = error_norm(n, h, tb->e, S + 1, k, s->y, s->ynew, s->rtol, s->atol);
            if (!isfinite(err)) {                           /* NaN/inf: retry much smaller */
                nonfinite = 1;
                rejected = 1;
                s->nreject++;
                h *= EP_MIN_FACTOR;
                continue;
            }
            if (err < 1.0) {
                double factor = err == 0.0 ? EP_MAX_FACTOR
                                           : fmin(EP_MAX_FACTOR, EP_SAFETY * pow(err, exponent));
                if (rejected && factor > 1.0) factor = 1.0;
                while (j_out < n_out && t_out[j_out] <= t_new) {
                    dense(tb, n, s->y, k, h, (t_out[j_out] - s->t) / h,
                          y_out + (size_t)j_out * n);
                    j_out++;
                }
                memcpy(s->y, s->ynew, sizeof(double) * n);
                memcpy(s->f, k + (size_t)S * n, sizeof(double) * n);
                s->t = t_new;
                s->h = h * factor;
                s->naccept++;
                break;
            }
            rejected = 1;
            s->nreject++;
            h *= fmax(EP_MIN_FACTOR, EP_SAFETY * pow(err, exponent));
        }
    }
out:
    *n_written = j_out;
    return status;
}
