"""The MPC's C kernels (``native.c``), compiled once per machine and loaded with ctypes: the iLQR
backward pass (:func:`backward_pass_c`), the closed-loop rollout on a MuJoCo-contact variant
(:class:`NativeRollout`, which calls MuJoCo's own ``mj_step`` from the already loaded libmujoco)
and the external-force ground variants ``smooth`` / ``spring_damper`` on the flat floor
(:class:`NativeExternal`: their force laws between ``mj_step1`` and ``mj_step2``, the rollout
and the finite-difference linearisation of one env step; :func:`external_support` says where
they apply). Measured per linearisation of one env step (forward differences, 2 substeps):
planar 488 → 177 µs, 3D hopper 955 → 339 µs, biped 842 → 155 µs (Python → C, ``smooth``).

The source is compiled by the system C compiler (``$CC``, default ``gcc``; ``-O3 -shared
-fPIC``) into ``$THROUGHCONTACT_CACHE`` (default ``~/.cache/throughcontact``), named by the
SHA-256 of the source and the command, so a compile (0.7 s measured with gcc 12) is paid once
and an edited source is rebuilt. The library is written under a temporary name and renamed into place, so
processes that compile at once (Ray workers) never load a half-written file.

:func:`library` returns None when no compiler is found or the compile fails
(:func:`native_status` says why); the iLQR solver then uses its NumPy backward pass and the
MPC its Python rollout loop (:func:`NativeRollout.available` False likewise: no libmujoco found).
``THROUGHCONTACT_NATIVE=0`` turns the C code off.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("native.c")
CFLAGS = ("-O3", "-shared", "-fPIC")
LIBS = ("-lm",)
_lib = None
_status: str | None = None


def cache_dir() -> Path:
    return Path(os.environ.get("THROUGHCONTACT_CACHE", Path.home() / ".cache" / "throughcontact"))


def _compile() -> ctypes.CDLL | None:
    global _status
    if os.environ.get("THROUGHCONTACT_NATIVE", "1") == "0":
        _status = "off (THROUGHCONTACT_NATIVE=0)"
        return None
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        _status = f"no C compiler ({cc!r} not found): the NumPy backward pass is used"
        return None
    if not SOURCE.exists():
        _status = f"the C source {SOURCE.name} is not installed: the NumPy backward pass is used"
        return None
    src = SOURCE.read_bytes()
    tag = hashlib.sha256(src + " ".join((cc,) + CFLAGS + LIBS).encode()).hexdigest()[:16]
    out = cache_dir() / f"native_{tag}.so"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
        os.close(fd)
        try:
            run = subprocess.run([cc, *CFLAGS, str(SOURCE), "-o", tmp, *LIBS], capture_output=True, text=True)
            if run.returncode != 0:
                _status = f"compile failed: {run.stderr.strip().splitlines()[-1] if run.stderr.strip() else run.returncode}"
                return None
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    try:
        lib = ctypes.CDLL(str(out))
    except OSError as exc:  # e.g. a cache written by another architecture
        _status = f"cannot load {out}: {exc}"
        return None
    p = ctypes.POINTER(ctypes.c_double)
    lib.backward_pass.restype = ctypes.c_int
    lib.backward_pass.argtypes = [ctypes.c_int] * 3 + [p] * 10 + [ctypes.c_double] + [p] * 6
    lib.backward_pass_work_size.restype = ctypes.c_int
    lib.backward_pass_work_size.argtypes = [ctypes.c_int] * 2
    lib.rollout.restype = ctypes.c_int
    lib.rollout.argtypes = [ctypes.c_void_p] * 3 + [p] * 3 + [ctypes.c_int] * 4 + [p] * 4 + [ctypes.c_void_p]
    lib.ext_model_size.restype = ctypes.c_int
    lib.ext_model_size.argtypes = []
    lib.ext_rollout.restype = ctypes.c_int
    lib.ext_rollout.argtypes = [ctypes.c_void_p, ctypes.c_int] + [p] * 4 + [ctypes.c_void_p]
    lib.fd_linearize_many.restype = None
    lib.fd_linearize_many.argtypes = ([ctypes.c_void_p] * 4 + [p] * 6 + [ctypes.c_int] * 5 + [p] * 2
                                      + [ctypes.c_double, ctypes.c_int] + [p] * 2)
    lib.ext_linearize_many.restype = None
    lib.ext_linearize_many.argtypes = ([ctypes.c_void_p, ctypes.c_int] + [p] * 2 + [ctypes.c_double, ctypes.c_int]
                                       + [p] * 2 + [ctypes.POINTER(ctypes.c_int)] + [p] * 3)
    _status = f"compiled ({out})"
    return lib


def library():
    """The loaded library, or None (see :func:`native_status`)."""
    global _lib, _status
    if _lib is None and _status is None:
        _lib = _compile()
    return _lib


def native_status() -> str:
    library()
    return _status


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def backward_pass_c(A, B, X, U, Xr, Ur, Qk, R, Qf, xT, mu, lo, hi):
    """The C backward pass: as :func:`.ilqr_solver.backward_pass` ((d, G, (lin, quad)) or None
    when Q_uu is not positive definite). Raises RuntimeError when the library is unavailable."""
    lib = library()
    if lib is None:
        raise RuntimeError(f"the C backward pass is unavailable: {_status}")
    T, nu = U.shape
    nx = X.shape[1]
    args = [np.ascontiguousarray(a, dtype=float) for a in (A, B, X, U, Xr, Ur, Qk, R, Qf, xT, lo, hi)]
    A, B, X, U, Xr, Ur, Qk, R, Qf, xT, lo, hi = args
    d = np.empty((T, nu))
    G = np.empty((T, nu, nx))
    dec = np.empty(2)
    work = np.empty(lib.backward_pass_work_size(nx, nu))
    rc = lib.backward_pass(T, nx, nu, _ptr(A), _ptr(B), _ptr(X), _ptr(U), _ptr(Xr), _ptr(Ur), _ptr(Qk), _ptr(R),
                           _ptr(Qf), _ptr(xT), float(mu), _ptr(lo), _ptr(hi), _ptr(d), _ptr(G), _ptr(dec), _ptr(work))
    if rc == 2:
        raise ValueError(f"the C backward pass supports at most 16 controls, got {nu}")
    if rc:
        return None
    return d, G, (float(dec[0]), float(dec[1]))


_mujoco_functions: dict = {}


def mujoco_function(name: str):
    """The address of the C function ``name`` (``mj_step``, ``mj_step1``, ...) in the libmujoco
    that the ``mujoco`` bindings loaded (the same library, so the same code and global state),
    or None when it is not found."""
    if name not in _mujoco_functions:
        import mujoco

        root = Path(mujoco.__file__).parent
        libs = sorted(root.glob("libmujoco.so*")) + sorted(root.parent.glob("mujoco*/libmujoco.so*"))
        address = 0
        for path in libs:
            try:
                address = ctypes.cast(getattr(ctypes.CDLL(str(path)), name), ctypes.c_void_p).value or 0
            except (OSError, AttributeError):
                continue
            if address:
                break
        _mujoco_functions[name] = address or None
    return _mujoco_functions[name]


def _rollout_arrays(nx: int, nu: int, c, G, X, U):
    """The rollout's arrays as C expects them: X (T+1, nx) and U (T, nu) C-contiguous (written in
    place), c (T, nu) and G (T, nu, nx) as contiguous float64 copies if needed."""
    T = U.shape[0]
    if X.shape != (T + 1, nx) or not (X.flags.c_contiguous and U.flags.c_contiguous):
        raise ValueError(f"the C rollout needs C-contiguous X ({T + 1}, {nx}) and U ({T}, {nu})")
    return np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(G, dtype=float)


def _batch_arrays(nx: int, nu: int, X, U):
    """A batch of linearisation points as C expects them: X (n, nx), U (n, nu) contiguous
    float64, and the outputs A (n, nx, nx), B (n, nx, nu) to fill."""
    X, U = (np.ascontiguousarray(a, dtype=float) for a in (X, U))
    n = X.shape[0]
    if X.shape != (n, nx) or U.shape != (n, nu):
        raise ValueError(f"the C linearisations need X (n, {nx}) and U (n, {nu}), got {X.shape}, {U.shape}")
    return X, U, np.empty((n, nx, nx)), np.empty((n, nx, nu))


#: the C stage-cost bound's largest state size (native.c MAX_NX)
MAX_BOUND_NX = 64


class _StageBound(ctypes.Structure):
    """native.c ``stage_bound``: stop a rollout once its stage cost exceeds ``bound``."""

    _fields_ = [(name, ctypes.POINTER(ctypes.c_double)) for name in ("Xr", "Ur", "Qk", "R", "lo", "hi")] \
        + [("bound", ctypes.c_double)]


def stage_bound(T: int, nx: int, Xr, Ur, Qk, R, lo, hi, bound: float):
    """The C bound for a rollout of T steps: references Xr (≥ T, nx), Ur (≥ T, nu), weights Qk
    (≥ T, nx, nx), R (nu, nu), the control box lo, hi (nu,) and the cost to exceed. Returns
    (structure, arrays it points into: keep them alive while it is used)."""
    if nx > MAX_BOUND_NX:
        raise ValueError(f"the C stage-cost bound supports at most {MAX_BOUND_NX} states, got {nx}")
    arrays = [np.ascontiguousarray(a[:T], dtype=float) for a in (Xr, Ur, Qk)] \
        + [np.ascontiguousarray(a, dtype=float) for a in (R, lo, hi)]
    return _StageBound(*(_ptr(a) for a in arrays), float(bound)), arrays


class NativeTransitionFD:
    """MuJoCo's ``mjd_transitionFD`` at many points in one C call (native.c ``fd_linearize_many``)
    on one (MjModel, MjData): what :class:`validate.sim.Linearizer` does per point from Python
    on the MuJoCo-contact variants, the same calls in the same order."""

    def __init__(self, m, d):
        self.lib = library()
        fd, fwd = mujoco_function("mjd_transitionFD"), mujoco_function("mj_forward")
        if self.lib is None or fd is None or fwd is None:
            raise RuntimeError(f"the C differences are unavailable: {_status if self.lib is None else 'libmujoco not found'}")
        self.m, self.d = m, d  # kept alive while the C side holds their pointers
        self.nx, self.nu = m.nq + m.nv, m.nu
        self._fixed = (fd, fwd, m._address, d._address, _ptr(d.qpos), _ptr(d.qvel), _ptr(d.ctrl),
                       _ptr(d.qacc_warmstart), _ptr(d.xfrc_applied), _ptr(d.qfrc_applied), m.nq, m.nv, m.nu, m.nbody)

    @staticmethod
    def available() -> bool:
        return library() is not None and all(mujoco_function(f) for f in ("mjd_transitionFD", "mj_forward"))

    def __call__(self, X, U, eps: float, centred: bool):
        """(A (n, nx, nx), B (n, nx, nu)) at the rows of X (n, nx), U (n, nu)."""
        X, U, A, B = _batch_arrays(self.nx, self.nu, X, U)
        self.lib.fd_linearize_many(*self._fixed, X.shape[0], _ptr(X), _ptr(U), float(eps), int(bool(centred)),
                                   _ptr(A), _ptr(B))
        return A, B


class NativeRollout:
    """The closed-loop rollout in C on one (MjModel, MjData): T steps of u_k = c_k + G_k x_k,
    ``mj_step``, x_{k+1} = (qpos, qvel). The data's array pointers and ``mj_step``'s address are
    taken once here (an MjData's arrays do not move), not on every rollout of the MPC."""

    def __init__(self, m, d):
        self.lib, step = library(), mujoco_function("mj_step")
        if self.lib is None or step is None:
            raise RuntimeError(f"the C rollout is unavailable: {_status if self.lib is None else 'libmujoco not found'}")
        self.nx, self.nu = m.nq + m.nv, m.nu
        self._fixed = (step, m._address, d._address, _ptr(d.qpos), _ptr(d.qvel), _ptr(d.ctrl), m.nq, m.nv, m.nu)

    @staticmethod
    def available() -> bool:
        return library() is not None and mujoco_function("mj_step") is not None

    def __call__(self, c: np.ndarray, G: np.ndarray, X: np.ndarray, U: np.ndarray, bound=None) -> int:
        """Fill X (T+1, nq+nv; X[0] given, the data already holding it) and U (T, nu) from
        c (T, nu) and G (T, nu, nx); all C-contiguous float64. ``bound``: a :func:`stage_bound`
        structure, or None. Returns the steps simulated (fewer than T: the bound was exceeded)."""
        T = U.shape[0]
        c, G = _rollout_arrays(self.nx, self.nu, c, G, X, U)
        return self.lib.rollout(*self._fixed, T, _ptr(c), _ptr(G), _ptr(X), _ptr(U),
                                None if bound is None else ctypes.byref(bound))


MAX_FEET, MAX_STOPS = 8, 4


class _ExtData(ctypes.Structure):
    """``ext_data`` of native.c: one MjData's address and the arrays the laws use."""

    _fields_ = [("d", ctypes.c_void_p)] + [(n, ctypes.POINTER(ctypes.c_double))
                                          for n in ("qpos", "qvel", "ctrl", "warm", "site_xpos", "xipos", "xfrc", "qfrc",
                                                    "qacc")]


class _ExtModel(ctypes.Structure):
    """``ext_model`` of native.c (the same field order and types)."""

    _fields_ = ([(n, ctypes.c_void_p) for n in ("step1", "step2", "fwd_velocity", "objvel", "m")]
                + [("data", _ExtData), ("aux", _ExtData)]
                + [(n, ctypes.c_int) for n in ("nq", "nv", "nu", "substeps", "nfeet", "law", "nstops")]
                + [("site", ctypes.c_int * MAX_FEET), ("body", ctypes.c_int * MAX_FEET),
                   ("radius", ctypes.c_double * MAX_FEET), ("mu", ctypes.c_double * MAX_FEET)]
                + [(n, ctypes.c_double) for n in ("f0", "kappa", "upsilon_hat", "dissipation", "smoothing", "k", "b")]
                + [("stop_qadr", ctypes.c_int * MAX_STOPS), ("stop_dadr", ctypes.c_int * MAX_STOPS),
                   ("stop", (ctypes.c_double * 5) * MAX_STOPS)]
                + [("forward", ctypes.c_void_p), ("nbody", ctypes.c_int)])


def _ext_data(d) -> _ExtData:
    out = _ExtData()
    out.d = d._address
    for name, arr in (("qpos", d.qpos), ("qvel", d.qvel), ("ctrl", d.ctrl), ("warm", d.qacc_warmstart),
                      ("site_xpos", d.site_xpos), ("xipos", d.xipos), ("xfrc", d.xfrc_applied),
                      ("qfrc", d.qfrc_applied), ("qacc", d.qacc)):
        setattr(out, name, _ptr(arr))
    return out


_EXT_FUNCTIONS = ("mj_step1", "mj_step2", "mj_fwdVelocity", "mj_objectVelocity", "mj_forward")


def external_support(contact, m) -> str | None:
    """Why the C external step cannot run ``contact`` (an env's contact variant) on model ``m``,
    or None when it can: the ``smooth`` and ``spring_damper`` laws on the flat floor, hinge and
    slide joints only (x = (qpos, qvel), nq = nv), at most 8 feet and 4 stops."""
    name = getattr(contact, "name", None)
    if name not in ("smooth", "spring_damper"):
        return f"no C law for the {name!r} variant"
    if not contact.terrain.flat:
        return "the C laws cover the flat floor only"
    if m.nq != m.nv or m.na:
        return "the C step needs hinge and slide joints only (nq = nv) and no activations"
    if len(contact.site_ids) > MAX_FEET or len(getattr(contact, "stops", ())) > MAX_STOPS:
        return f"the C step supports at most {MAX_FEET} feet and {MAX_STOPS} stops"
    lib = library()
    if lib is None:
        return _status
    if any(mujoco_function(f) is None for f in _EXT_FUNCTIONS):
        return "libmujoco not found"
    if lib.ext_model_size() != ctypes.sizeof(_ExtModel):
        return "ext_model layouts of native.c and native.py differ"
    return None


class NativeExternal:
    """The closed-loop rollout of an external-force ground variant in C (``ext_rollout`` of
    native.c) and the finite-difference linearisation of one env step, on one (MjModel, MjData):
    the same steps as ``substeps`` × ``mj_step1`` / ``contact.apply`` / ``mj_step2`` to
    rounding. Raises RuntimeError when :func:`external_support` gives a reason.

    The linearisation also uses a second, private MjData (``aux``, made on its first call: a
    rollout-only instance never needs it): it holds the position and velocity stages of the
    first substep at the linearisation point, which the velocity and control perturbations
    reuse (MuJoCo's own ``mjd_transitionFD`` skips the same stages)."""

    def __init__(self, contact, m, d):
        from assets.mjcf_spec import DISSIPATION_SMOOTHING

        why = external_support(contact, m)
        if why is not None:
            raise RuntimeError(f"the C external step is unavailable: {why}")
        self.lib = library()
        self.m, self.d, self.aux = m, d, None  # kept alive while the C side holds their pointers
        e = self.e = _ExtModel()
        e.step1, e.step2, e.fwd_velocity, e.objvel, e.forward = (mujoco_function(f) for f in _EXT_FUNCTIONS)
        e.m, e.nbody = m._address, m.nbody
        e.data = _ext_data(d)
        e.nq, e.nv, e.nu, e.substeps = m.nq, m.nv, m.nu, int(contact.substeps)
        e.nfeet = len(contact.site_ids)
        for i, (s, b) in enumerate(zip(contact.site_ids, contact.body_ids)):
            e.site[i], e.body[i] = int(s), int(b)
            e.radius[i], e.mu[i] = float(contact.radius[i]), float(contact.mu[i])
        if contact.name == "smooth":
            e.law = 0
            e.f0, e.kappa, e.upsilon_hat = contact.f0, contact.kappa, contact.upsilon_hat
            e.dissipation, e.smoothing = contact.dissipation, float(DISSIPATION_SMOOTHING)
            e.nstops = len(contact.stops)
            for n, (qadr, dadr, r_min, r_max, k, b, ks) in enumerate(contact.stops):
                e.stop_qadr[n], e.stop_dadr[n] = qadr, dadr
                for c, v in enumerate((r_min, r_max, k, b, ks)):
                    e.stop[n][c] = v
        else:
            e.law, e.k, e.b, e.nstops = 1, float(contact.k), float(contact.b), 0
        self._ref = ctypes.byref(e)
        self.nx, self.nu = m.nq + m.nv, m.nu
        lo, hi = m.actuator_ctrlrange.T
        self._lo, self._hi = np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float)
        self._limited = np.ascontiguousarray(m.actuator_ctrllimited, dtype=np.intc)
        self._work = np.empty(4 * self.nx + 2 * self.nu + m.nv)

    def rollout(self, c: np.ndarray, G: np.ndarray, X: np.ndarray, U: np.ndarray, bound=None) -> int:
        """As :meth:`NativeRollout.__call__`, over env steps of the variant."""
        T = U.shape[0]
        c, G = _rollout_arrays(self.nx, self.nu, c, G, X, U)
        return self.lib.ext_rollout(self._ref, T, _ptr(c), _ptr(G), _ptr(X), _ptr(U),
                                    None if bound is None else ctypes.byref(bound))

    def _make_aux(self):
        """The linearisation's second MjData, made on first use."""
        if self.aux is None:
            import mujoco

            self.aux = mujoco.MjData(self.m)
            self.e.aux = _ext_data(self.aux)

    def linearize(self, x, u, eps: float, centred: bool):
        """(A (nx, nx), B (nx, nu)) of one env step at (x, u) by the differences of
        :class:`validate.sim.Linearizer`, the contact solver's warm start computed in C as the
        Linearizer does (state and controls set, warm start and applied forces zeroed,
        ``mj_forward``, the law, ``mj_forward``: its qacc)."""
        A, B = self.linearize_many(np.asarray(x, dtype=float)[None], np.asarray(u, dtype=float)[None], eps, centred)
        return A[0], B[0]

    def linearize_many(self, X, U, eps: float, centred: bool):
        """:meth:`linearize` at every row of X (n, nx), U (n, nu), in one call: (A (n, nx, nx),
        B (n, nx, nu))."""
        self._make_aux()
        X, U, A, B = _batch_arrays(self.nx, self.nu, X, U)
        self.lib.ext_linearize_many(self._ref, X.shape[0], _ptr(X), _ptr(U), float(eps), int(bool(centred)),
                                    _ptr(self._lo), _ptr(self._hi),
                                    self._limited.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
                                    _ptr(A), _ptr(B), _ptr(self._work))
        return A, B
