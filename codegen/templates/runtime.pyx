# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
"""The epicycle runtime: one compiled module that runs every generated model kernel.

Part of epicycle's code generator (codegen/templates/runtime.pyx, compiled once per
machine into ``generated/runtime_<hash>/`` by :func:`epicycle.codegen.compile.runtime`).
A model variant compiles only its C kernel (``<module>_kernel.so``, exporting
``ep_prepare``, ``ep_rhs``, ``ep_jac``, ``ep_outputs``, its sizes, Jacobian pattern,
the parameters its prepared values depend on and its code hash); :class:`Kernel` loads
it with ``dlopen`` and calls it through function pointers, with thin entry points:
inputs are taken without a copy when they already are C-contiguous float64 arrays of
the right shape (checked in C), anything else is copied once, results go into ``out``
when it is given, ``*_many`` evaluate many states in one call, and :class:`RungeKutta`
runs a whole integration in C (``rk.c``).  The parameter-only values ``q =
ep_prepare(p)`` are computed once per parameter vector: kept by each ``Kernel`` for
its single-state calls (recomputed when one of the ``p`` entries they depend on
changes), once per call by ``*_many``, once per integration by :class:`RungeKutta`.
Single-state calls keep the GIL (releasing and taking it back cost about a fifth of
the entry point's overhead, measured in docs/performance.md); ``*_many`` and the
integration release it.  One runtime instead of a
Cython wrapper per variant: that wrapper was 1.6 MB of C and three quarters of every
variant's compile time.
"""

import numpy as np
from scipy.sparse import csc_matrix

cimport numpy as cnp
from posix.dlfcn cimport RTLD_LOCAL, RTLD_NOW, dlerror, dlopen, dlsym

cnp.import_array()

ctypedef void (*ep_fn)(double t, const double *y, const double *p, const double *q,
                      double *out) noexcept nogil
ctypedef void (*ep_prep_fn)(const double *p, double *q) noexcept nogil

cdef extern from "rk.h":
    ctypedef void (*ep_rhs_fn)(double t, const double *y, const double *p, const double *q,
                               double *dy) noexcept nogil
    ctypedef struct ep_rk:
        int n
        double t, h
        double *y
        long nfev, naccept, nreject
    size_t ep_rk_work_size(int method, int n) nogil
    int ep_rk_init(ep_rk *s, int method, int n, double t0, const double *y0, const double *p,
                   const double *q, ep_rhs_fn f, double rtol, const double *atol, double hmax, double h0,
                   double *work) nogil
    int ep_rk_advance(ep_rk *s, ep_rhs_fn f, const double *p, const double *q, double t_end,
                      const double *t_out, long n_out, double *y_out, long *n_written,
                      long max_steps) nogil

cdef extern from *:
    """
    #include <string.h>
    /* whether this CPU runs code built for the instruction-set level ("": baseline) */
    static int ep_cpu_supports(const char *level)
    {
        if (level[0] == '\\0') return 1;
    #if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
        __builtin_cpu_init();
        if (strcmp(level, "x86-64-v3") == 0) return __builtin_cpu_supports("x86-64-v3") > 0;
    #endif
        return 0;
    }
    """
    int ep_cpu_supports(const char *level) nogil


def cpu_supports(str level):
    """Whether this CPU runs kernels built for ``level`` (``""``, the baseline, or
    ``"x86-64-v3"``), asked of the CPU itself (``__builtin_cpu_supports``)."""
    return bool(ep_cpu_supports(level.encode()))


KERNEL_ABI = 2
"""Version of the symbols a kernel exports (codegen/templates/kernel.c.j2)."""


cdef class Kernel


cdef const double[::1] _contiguous(object a, Py_ssize_t n, str name):
    """The data of ``a`` as a C-contiguous double view (copies strided views)."""
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n},), got {np.shape(a)}")
    return arr


# The per-call entry points below take their inputs without a copy when they already
# are C-contiguous float64 arrays of the right shape (checked in C: type, dtype, flags,
# shape), copy anything else once, and write into ``out`` when it is given (a writable
# C-contiguous float64 array of the result's shape), else into a new array.

cdef tuple _shape(int ndim, Py_ssize_t n0, Py_ssize_t n1):
    if ndim == 1:
        return (n0,)
    return (n0, n1)


cdef inline cnp.ndarray _arg(object a, int ndim, Py_ssize_t n0, Py_ssize_t n1, str name):
    cdef cnp.ndarray arr
    if cnp.PyArray_Check(a):
        arr = <cnp.ndarray> a
        if (cnp.PyArray_TYPE(arr) == cnp.NPY_DOUBLE and cnp.PyArray_NDIM(arr) == ndim
                and cnp.PyArray_IS_C_CONTIGUOUS(arr) and cnp.PyArray_DIM(arr, 0) == n0
                and (ndim == 1 or cnp.PyArray_DIM(arr, 1) == n1)):
            return arr
    arr = np.ascontiguousarray(a, dtype=np.float64)
    shape = _shape(ndim, n0, n1)
    if arr.ndim != ndim or arr.shape[0] != n0 or (ndim == 2 and arr.shape[1] != n1):
        raise ValueError(f"{name} must have shape {shape}, got {np.shape(a)}")
    return arr


cdef inline cnp.ndarray _out(object out, int ndim, Py_ssize_t n0, Py_ssize_t n1, str name):
    cdef cnp.npy_intp dims[2]
    cdef cnp.ndarray arr
    dims[0] = n0
    dims[1] = n1
    if out is None:
        return cnp.PyArray_EMPTY(ndim, dims, cnp.NPY_DOUBLE, 0)
    if cnp.PyArray_Check(out):
        arr = <cnp.ndarray> out
        if (cnp.PyArray_TYPE(arr) == cnp.NPY_DOUBLE and cnp.PyArray_NDIM(arr) == ndim
                and cnp.PyArray_IS_C_CONTIGUOUS(arr) and cnp.PyArray_ISWRITEABLE(arr)
                and cnp.PyArray_DIM(arr, 0) == n0 and (ndim == 1 or cnp.PyArray_DIM(arr, 1) == n1)):
            return arr
    shape = _shape(ndim, n0, n1)
    raise ValueError(f"{name} must be a writable C-contiguous float64 array of shape {shape}, "
                     f"got {type(out).__name__} {getattr(out, 'dtype', '')} {np.shape(out)}")


cdef inline double* _ptr(cnp.ndarray a):
    return <double*> cnp.PyArray_DATA(a)


cdef inline cnp.ndarray _call_one(Kernel k, ep_fn fn, Py_ssize_t n_out, double t, y, p,
                                  out):
    """``fn`` at one state: checked inputs, ``out`` of ``n_out`` values (or a new array).
    Runs with the GIL held, which also guards the kernel's cached ``q``."""
    cdef cnp.ndarray ya = _arg(y, 1, k.N_STATES, 0, "y")
    cdef cnp.ndarray pa = _arg(p, 1, k.N_PARAMS, 0, "p")
    cdef cnp.ndarray oa = _out(out, 1, n_out, 0, "out")
    cdef const double *pp = _ptr(pa)
    fn(t, _ptr(ya), pp, k._prepared(pp), _ptr(oa))
    return oa


cdef inline cnp.ndarray _call_many(Kernel k, ep_fn fn, Py_ssize_t n_out, ts, ys, p, out):
    """``fn`` at many states: ts (m,), ys (m, ns) -> (m, n_out); q prepared once."""
    cdef Py_ssize_t ns = k.N_STATES
    cdef cnp.ndarray ta = _arg(ts, 1, np.size(ts), 0, "ts")
    cdef Py_ssize_t i, m = ta.shape[0]
    cdef cnp.ndarray ya = _arg(ys, 2, m, ns, "ys")
    cdef cnp.ndarray pa = _arg(p, 1, k.N_PARAMS, 0, "p")
    cdef cnp.ndarray oa = _out(out, 2, m, n_out, "out")
    cdef cnp.ndarray qa = k._new_q()
    cdef double *tp = _ptr(ta)
    cdef double *yp = _ptr(ya)
    cdef double *pp = _ptr(pa)
    cdef double *qp = _ptr(qa)
    cdef double *op = _ptr(oa)
    cdef ep_prep_fn prep = k._prepare
    with nogil:
        prep(pp, qp)
        for i in range(m):
            fn(tp[i], yp + i * ns, pp, qp, op + i * n_out)
    return oa


#: compiled integration methods (codegen/templates/rk.h)
RK_METHODS = {"bs23": 0, "dopri5": 1}
#: status codes of RungeKutta.advance
RK_STATUS = {0: "reached the end time", 1: "maximum number of steps reached",
             2: "step size below 10 ulp of t (stiff transient or discontinuity)",
             3: "the right-hand side returned NaN or inf at every step size tried"}



cdef void* _symbol(void *handle, str name, str path) except NULL:
    cdef void *ptr = dlsym(handle, name.encode())
    if ptr == NULL:
        raise ImportError(f"{path}: the kernel exports no symbol {name} (not an epicycle "
                          "kernel, or one of another ABI); rebuild it with `python codegen/build.py`")
    return ptr


cdef class Kernel:
    """One model variant's compiled kernel (``<module>_kernel.so``), loaded by path.

    Attributes ``N_STATES``, ``N_PARAMS``, ``NNZ``, ``N_OUTPUTS``, ``N_PREPARED``,
    ``PREPARED_DEPS`` (the entries of ``p`` the prepared values depend on), ``ISA`` (the
    instruction-set level it was compiled for, ``""`` for the baseline), ``JAC_INDICES`` and
    ``JAC_INDPTR`` (the CSC pattern of :meth:`jac_values`) and ``CODE_HASH`` come from the
    kernel itself.
    """

    cdef ep_fn _rhs, _jac, _outputs
    cdef ep_prep_fn _prepare
    cdef void *_handle
    cdef const int *_deps
    cdef readonly Py_ssize_t N_STATES, N_PARAMS, NNZ, N_OUTPUTS, N_PREPARED
    cdef readonly str CODE_HASH, ISA, path
    cdef readonly object JAC_INDICES, JAC_INDPTR, PREPARED_DEPS, _JAC_ROWS, _JAC_COLS
    cdef Py_ssize_t _n_deps
    cdef object _q, _dep_vals
    cdef double *_qp
    cdef unsigned long long *_dvp
    cdef bint _q_valid
    RK_STATUS = RK_STATUS
    RK_METHODS = RK_METHODS

    def __init__(self, str path):
        self.path = path
        self._handle = dlopen(path.encode(), RTLD_NOW | RTLD_LOCAL)
        if self._handle == NULL:
            err = dlerror()
            raise ImportError(f"cannot load kernel {path}: "
                              f"{err.decode(errors='replace') if err != NULL else 'dlopen failed'}")
        cdef int *abi = <int*> _symbol(self._handle, "ep_abi", path)
        if abi[0] != KERNEL_ABI:
            raise ImportError(f"{path}: kernel ABI {abi[0]}, this runtime runs {KERNEL_ABI}; "
                              "rebuild it with `python codegen/build.py`")
        cdef long *sizes = <long*> _symbol(self._handle, "ep_sizes", path)
        self.N_STATES, self.N_PARAMS, self.NNZ, self.N_OUTPUTS = sizes[0], sizes[1], sizes[2], sizes[3]
        self.N_PREPARED, self._n_deps = sizes[4], sizes[5]
        self.CODE_HASH = (<const char*> _symbol(self._handle, "ep_code_hash", path)).decode()
        self.ISA = (<const char*> _symbol(self._handle, "ep_isa", path)).decode()
        if not ep_cpu_supports(<const char*> _symbol(self._handle, "ep_isa", path)):
            raise ImportError(f"{path}: the kernel was compiled for {self.ISA}, which this CPU "
                              "does not have; rebuild it here with `python codegen/build.py` "
                              "(EPICYCLE_ISA=baseline builds kernels every x86-64 CPU runs)")
        cdef int *ind = <int*> _symbol(self._handle, "ep_jac_indices", path)
        cdef int *ptr = <int*> _symbol(self._handle, "ep_jac_indptr", path)
        self.JAC_INDICES = np.array([ind[k] for k in range(self.NNZ)], dtype=np.int32)
        self.JAC_INDPTR = np.array([ptr[k] for k in range(self.N_STATES + 1)], dtype=np.int32)
        self._JAC_ROWS = self.JAC_INDICES.astype(np.intp)
        self._JAC_COLS = np.repeat(np.arange(self.N_STATES, dtype=np.intp),
                                   np.diff(self.JAC_INDPTR))
        self._rhs = <ep_fn> _symbol(self._handle, "ep_rhs", path)
        self._jac = <ep_fn> _symbol(self._handle, "ep_jac", path)
        self._outputs = <ep_fn> _symbol(self._handle, "ep_outputs", path)
        self._prepare = <ep_prep_fn> _symbol(self._handle, "ep_prepare", path)
        self._deps = <const int*> _symbol(self._handle, "ep_prep_deps", path)
        self.PREPARED_DEPS = np.array([self._deps[k] for k in range(self._n_deps)], dtype=np.intp)
        self._q = self._new_q()
        self._qp = _ptr(self._q)
        self._dep_vals = np.zeros(max(self._n_deps, 1), dtype=np.uint64)
        self._dvp = <unsigned long long*> cnp.PyArray_DATA(self._dep_vals)
        self._q_valid = False

    cdef cnp.ndarray _new_q(self):
        return np.empty(max(self.N_PREPARED, 1))

    cdef const double* _prepared(self, const double *p):
        """The cached q for parameters p, recomputed when an entry it depends on has other
        bits than when it was computed (so a NaN, or -0.0 for 0.0, recomputes)."""
        cdef Py_ssize_t i
        cdef const unsigned long long *pb = <const unsigned long long*> p
        cdef bint same = self._q_valid
        if same:
            for i in range(self._n_deps):
                if pb[self._deps[i]] != self._dvp[i]:
                    same = False
                    break
        if not same:
            self._prepare(p, self._qp)
            for i in range(self._n_deps):
                self._dvp[i] = pb[self._deps[i]]
            self._q_valid = True
        return self._qp

    def prepare(self, p):
        """The kernel's parameter-only values q = ep_prepare(p), shape (self.N_PREPARED,)
        (the entries of p they depend on: ``PREPARED_DEPS``)."""
        cdef cnp.ndarray pa = _arg(p, 1, self.N_PARAMS, 0, "p")
        cdef cnp.ndarray qa = self._new_q()
        self._prepare(_ptr(pa), _ptr(qa))
        return qa[:self.N_PREPARED]

    def __repr__(self):
        return f"Kernel({self.path!r}: {self.N_STATES} states, {self.NNZ} Jacobian nonzeros)"

    def rhs(self, double t, y, p, out=None):
        """dy/dt at (t, y) for parameters p, shape (self.N_STATES,); written into ``out`` if given."""
        return _call_one(self, self._rhs, self.N_STATES, t, y, p, out)

    def rhs_many(self, ts, ys, p, out=None):
        """dy/dt at many states: ts (m,), ys (m, self.N_STATES) -> (m, self.N_STATES)."""
        return _call_many(self, self._rhs, self.N_STATES, ts, ys, p, out)

    def jac_values(self, double t, y, p, out=None):
        """Nonzero Jacobian values in the order of self.JAC_INDICES / self.JAC_INDPTR (CSC), shape (self.NNZ,)."""
        return _call_one(self, self._jac, self.NNZ, t, y, p, out)

    def jac(self, double t, y, p, out=None):
        """Dense Jacobian df/dy, shape (self.N_STATES, self.N_STATES); ``out`` is filled if given."""
        vals = self.jac_values(t, y, p)
        if out is None:
            out = np.zeros((self.N_STATES, self.N_STATES))
        else:
            _out(out, 2, self.N_STATES, self.N_STATES, "out")
            out.fill(0.0)
        out[self._JAC_ROWS, self._JAC_COLS] = vals
        return out

    def jac_sparse(self, double t, y, p):
        """Sparse (CSC) Jacobian df/dy with the derived pattern."""
        return csc_matrix((self.jac_values(t, y, p), self.JAC_INDICES, self.JAC_INDPTR),
                          shape=(self.N_STATES, self.N_STATES))

    def outputs(self, double t, y, p, out=None):
        """Output signals at one state (see OUTPUT_NAMES in the variant's meta.json)."""
        return _call_one(self, self._outputs, self.N_OUTPUTS, t, y, p, out)

    def outputs_many(self, ts, ys, p, out=None):
        """Output signals at many samples: ts (m,), ys (m, self.N_STATES) -> (m, self.N_OUTPUTS)."""
        return _call_many(self, self._outputs, self.N_OUTPUTS, ts, ys, p, out)

    def rhs_repeat(self, double t, y, p, long count):
        """Evaluate the rhs ``count`` times in C (to time one call without Python overhead)."""
        cdef cnp.ndarray ya = _arg(y, 1, self.N_STATES, 0, "y")
        cdef cnp.ndarray pa = _arg(p, 1, self.N_PARAMS, 0, "p")
        cdef cnp.ndarray oa = _out(None, 1, self.N_STATES, 0, "out")
        cdef cnp.ndarray qa = self._new_q()
        cdef long i
        cdef double *yp = _ptr(ya)
        cdef double *pp = _ptr(pa)
        cdef double *qp = _ptr(qa)
        cdef double *op = _ptr(oa)
        with nogil:
            self._prepare(pp, qp)
            for i in range(count):
                self._rhs(t, yp, pp, qp, op)
        return oa

    def RungeKutta(self, str method, double t0, y0, p, double rtol, atol, double hmax=0.0,
                   double h0=0.0):
        """A :class:`RungeKutta` integration of this kernel (see there)."""
        return RungeKutta(self, method, t0, y0, p, rtol, atol, hmax, h0)


cdef class RungeKutta:
    """Embedded explicit Runge-Kutta integration of a kernel, entirely in C.

    Parameters
    ----------
    kernel : Kernel
    method : {"bs23", "dopri5"}
        Bogacki-Shampine 3(2) or Dormand-Prince 5(4).
    t0 : float
        Start time (s).
    y0 : array_like, shape (N_STATES,)
        Start state.
    p : array_like, shape (self.k.N_PARAMS,)
        Packed parameters (kept by reference for the life of the integrator).
    rtol : float
        Relative tolerance (> 0).
    atol : array_like, shape (N_STATES,)
        Absolute tolerances in state units (> 0).
    hmax : float, optional
        Largest step (s); 0 means no limit.
    h0 : float, optional
        First step (s); 0 chooses it from the local derivatives.
    """

    cdef ep_rk s
    cdef Kernel k
    cdef Py_ssize_t n
    cdef object _work, _atol, _p, _q
    cdef double[::1] work_v, q_v
    cdef const double[::1] atol_v, p_v

    def __init__(self, Kernel kernel, str method, double t0, y0, p, double rtol, atol,
                 double hmax=0.0, double h0=0.0):
        self.k = kernel
        self.n = kernel.N_STATES
        if method not in RK_METHODS:
            raise ValueError(f"method {method!r} is not one of {sorted(RK_METHODS)}")
        if not (rtol > 0.0 and np.isfinite(rtol)):
            raise ValueError(f"rtol must be a positive finite number, got {rtol!r}")
        if not (hmax >= 0.0 and np.isfinite(hmax)):
            raise ValueError(f"hmax must be >= 0 (0: no limit), got {hmax!r}")
        cdef const double[::1] yv = _contiguous(y0, self.n, "y0")
        if not np.all(np.isfinite(yv)):
            raise ValueError("y0 must be finite")
        self._atol = np.array(_contiguous(atol, self.n, "atol"))
        if not np.all(self._atol > 0.0):
            raise ValueError("atol must be positive in every component")
        self._p = np.array(_contiguous(p, self.k.N_PARAMS, "p"))
        self.atol_v = self._atol
        self.p_v = self._p
        self._q = kernel._new_q()
        self.q_v = self._q
        kernel._prepare(&self.p_v[0], &self.q_v[0])
        cdef int m = RK_METHODS[method]
        self._work = np.empty(ep_rk_work_size(m, self.n))
        self.work_v = self._work
        with nogil:
            ep_rk_init(&self.s, m, <int> self.n, t0, &yv[0], &self.p_v[0], &self.q_v[0],
                       <ep_rhs_fn> self.k._rhs, rtol,
                       &self.atol_v[0], hmax, h0, &self.work_v[0])

    def advance(self, double t_end, t_out, long max_steps=1000000000):
        """Integrate to ``t_end``; the states at the ascending times ``t_out``.

        Returns
        -------
        y_out : ndarray, shape (k, N_STATES)
            States at ``t_out[:k]``; ``k < len(t_out)`` only when the run stopped early.
        status : int
            Key of ``RK_STATUS`` (0: reached ``t_end``).
        """
        tarr = np.ascontiguousarray(t_out, dtype=np.float64).reshape(-1)
        if not t_end >= self.s.t:
            raise ValueError(f"t_end = {t_end!r} lies before the current time {self.s.t!r}")
        if tarr.size and (tarr[0] < self.s.t or tarr[-1] > t_end or np.any(np.diff(tarr) < 0)):
            raise ValueError(f"t_out must be ascending within [{self.s.t!r}, {t_end!r}]")
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
        out = np.empty((tarr.size, self.n))
        cdef double[:, ::1] ov = out
        cdef const double[::1] tv = tarr
        cdef long n_out = tarr.size, written = 0
        cdef int status
        cdef double dummy = 0.0
        with nogil:
            status = ep_rk_advance(&self.s, <ep_rhs_fn> self.k._rhs, &self.p_v[0],
                                   &self.q_v[0], t_end,
                                   &tv[0] if n_out else &dummy, n_out,
                                   &ov[0, 0] if n_out else &dummy, &written, max_steps)
        return out[:written], status

    @property
    def t(self):
        """Time of the last accepted step (s)."""
        return self.s.t

    @property
    def h(self):
        """Next step size to try (s)."""
        return self.s.h

    @property
    def y(self):
        """State at ``t`` (a copy)."""
        return np.array(<double[:self.n]> self.s.y)

    @property
    def stats(self):
        """Right-hand side evaluations, accepted and rejected steps."""
        return {"nfev": self.s.nfev, "naccept": self.s.naccept, "nreject": self.s.nreject}
