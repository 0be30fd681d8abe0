"""The MPC's C kernels (``native.c``), compiled once per machine and loaded with ctypes: the iLQR
backward pass (:func:`backward_pass_c`) and the closed-loop rollout on a MuJoCo-contact variant
(:class:`NativeRollout`, which calls MuJoCo's own ``mj_step`` from the already loaded libmujoco).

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
    lib.rollout.restype = None
    lib.rollout.argtypes = [ctypes.c_void_p] * 3 + [p] * 3 + [ctypes.c_int] * 4 + [p] * 4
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


_mj_step = None


def mj_step_pointer():
    """The address of ``mj_step`` in the libmujoco that the ``mujoco`` bindings loaded (the same
    library, so the same code and global state), or None when it is not found."""
    global _mj_step
    if _mj_step is None:
        import mujoco

        root = Path(mujoco.__file__).parent
        libs = sorted(root.glob("libmujoco.so*")) + sorted(root.parent.glob("mujoco*/libmujoco.so*"))
        _mj_step = 0
        for path in libs:
            try:
                _mj_step = ctypes.cast(ctypes.CDLL(str(path)).mj_step, ctypes.c_void_p).value or 0
            except (OSError, AttributeError):
                continue
            if _mj_step:
                break
    return _mj_step or None


class NativeRollout:
    """The closed-loop rollout in C on one (MjModel, MjData): T steps of u_k = c_k + G_k x_k,
    ``mj_step``, x_{k+1} = (qpos, qvel). The data's array pointers and ``mj_step``'s address are
    taken once here (an MjData's arrays do not move), not on every rollout of the MPC."""

    def __init__(self, m, d):
        self.lib, step = library(), mj_step_pointer()
        if self.lib is None or step is None:
            raise RuntimeError(f"the C rollout is unavailable: {_status if self.lib is None else 'libmujoco not found'}")
        self.nx, self.nu = m.nq + m.nv, m.nu
        self._fixed = (step, m._address, d._address, _ptr(d.qpos), _ptr(d.qvel), _ptr(d.ctrl), m.nq, m.nv, m.nu)

    @staticmethod
    def available() -> bool:
        return library() is not None and mj_step_pointer() is not None

    def __call__(self, c: np.ndarray, G: np.ndarray, X: np.ndarray, U: np.ndarray) -> None:
        """Fill X (T+1, nq+nv; X[0] given, the data already holding it) and U (T, nu) from
        c (T, nu) and G (T, nu, nx); all C-contiguous float64."""
        T = U.shape[0]
        if X.shape != (T + 1, self.nx) or not (X.flags.c_contiguous and U.flags.c_contiguous):
            raise ValueError(f"the C rollout needs C-contiguous X ({T + 1}, {self.nx}) and U ({T}, {self.nu})")
        c = np.ascontiguousarray(c, dtype=float)
        G = np.ascontiguousarray(G, dtype=float)
        self.lib.rollout(*self._fixed, T, _ptr(c), _ptr(G), _ptr(X), _ptr(U))
