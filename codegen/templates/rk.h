/* Embedded explicit Runge-Kutta integration loop, compiled into every model variant.
 *
 * Part of epicycle's code generator (codegen/templates/rk.h, rk.c): the loop calls the
 * variant's generated right-hand side through a function pointer, so that a whole
 * integration runs in compiled code with no Python call per step.
 *
 * Methods (embedded pairs with local extrapolation and continuous extension):
 *   EP_RK_BS23   Bogacki-Shampine 3(2), Hermite cubic dense output;
 *   EP_RK_DOPRI5 Dormand-Prince 5(4), Shampine's quartic dense output.
 * Error control, step-size control and the first-step choice follow Hairer, Norsett &
 * Wanner, "Solving Ordinary Differential Equations I", sec. II.4 (RMS norm of the error
 * over atol + rtol max(|y|, |y_new|), safety 0.9, factor bounds 0.2 .. 10).
 */
#ifndef EPICYCLE_RK_H
#define EPICYCLE_RK_H

#include <stddef.h>

/* the kernel's rhs: p the parameters, q = ep_prepare(p) (kernel.c.j2) */
typedef void (*ep_rhs_fn)(double t, const double *y, const double *p, const double *q,
                          double *dy);

enum { EP_RK_BS23 = 0, EP_RK_DOPRI5 = 1 };

/* status codes of ep_rk_advance */
enum {
    EP_RK_DONE = 0,           /* reached t_end */
    EP_RK_MAX_STEPS = 1,      /* max_steps attempted steps used before t_end */
    EP_RK_STEP_TOO_SMALL = 2, /* the error control drove h below 10 ulp(t) */
    EP_RK_NONFINITE = 3       /* the right-hand side returned NaN/inf at every step size */
};

typedef struct {
    int method, n, n_stages;
    double t, h;        /* time of y; next step size to try */
    double rtol, hmax;  /* hmax <= 0: no limit */
    const double *atol; /* n absolute tolerances (owned by the caller) */
    double *y, *f;      /* state at t and f(t, y) (first-same-as-last) */
    double *k;          /* stages, (n_stages + 1) x n */
    double *ynew, *ytmp;
    long nfev, naccept, nreject;
} ep_rk;

/* Doubles of work space ep_rk_init needs for `method` and `n` states. */
size_t ep_rk_work_size(int method, int n);

/* Set up the integrator at (t0, y0); h0 <= 0 chooses the first step automatically.
 * Returns 0, or -1 for an unknown method. */
int ep_rk_init(ep_rk *s, int method, int n, double t0, const double *y0, const double *p,
               const double *q, ep_rhs_fn f, double rtol, const double *atol, double hmax, double h0,
               double *work);

/* Integrate from s->t to t_end, writing y at the n_out ascending times t_out (each in
 * [s->t, t_end]) into y_out (n_out x n, row-major) by dense output.  On return
 * *n_written outputs are valid and s holds the last accepted state. */
int ep_rk_advance(ep_rk *s, ep_rhs_fn f, const double *p, const double *q, double t_end,
                  const double *t_out, long n_out, double *y_out, long *n_written,
                  long max_steps);

#endif
