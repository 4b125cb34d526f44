"""Named layouts of the flat float64 arrays between the Python packers and the numba kernels.

Every compiled controller has three layouts, declared here once as lists of :class:`Field`
(name, size; a size may be an expression of the dimensions ``n`` (thrusters), ``nc`` (RBF
centres), ``m`` (PEFC-FA unknowns), ``nd`` (diagnostic fields)):

- parameters ``p`` (read only): the shared :data:`HEADER` first, then the controller's own;
- state ``s`` (mutated by the kernel): the shared :data:`KINEMATIC_STATE` first;
- diagnostics ``diag``: one value per name of ``diagnostic_names`` (public: the run dataset's
  ``diag_<name>`` variables), so that array has no table; its offsets travel in the header's
  ``diag_offsets`` field.

From one declaration :class:`Layout` generates the field indices (an ``IntEnum``: numba freezes
its members as compile-time constants), the packer with a size assert per field and for the
whole array, the unpacker (for tests), the diagnostic names and a signature.  A packed ``p`` or
``s`` starts with a table::

    a[0]          signature of the layout (crc of its names and sizes)
    a[1 + k]      start of field k          (k = Index.<name>, declaration order)
    a[1 + F]      end of the array          (F fields; field k ends where k + 1 starts)
    a[2 + F:]     the fields, in declaration order

Kernels read fields through the small accessors below (``view(p, P.theta_max)``,
``value(p, P.sample_time)``); the signature lets a kernel refuse an array packed for another
layout (e.g. a numba cache compiled against an older declaration).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit


class Field(NamedTuple):
    """One named block of a flat array: ``size`` is an int or an expression of the dimensions."""

    name: str
    size: int | str = 1
    doc: str = ""
    labels: tuple[str, ...] | None = None  # diagnostic names (default: name or name_1..name_k)
    default: float | None = None  # state fields: initial value when the packer is not given one


class Layout:
    """An ordered declaration of fields, and everything generated from it."""

    def __init__(self, name: str, fields: Sequence[Field], *, table: bool = True):
        names = [f.name for f in fields]
        dupes = sorted({x for x in names if names.count(x) > 1})
        if dupes:
            raise ValueError(f"layout {name}: duplicate fields {dupes}")
        self.name = name
        self.fields = tuple(fields)
        self.table = table
        #: field index k of each name (the kernels' compile-time constants)
        self.Index = IntEnum(name, [(f.name, k) for k, f in enumerate(self.fields)])
        spec = ";".join(f"{f.name}:{f.size}" for f in self.fields)
        #: fits a float64 exactly; a kernel compares it to a[0]
        self.signature = zlib.crc32(f"{name}|{spec}".encode()) & 0xFFFFFF

    def __len__(self) -> int:
        return len(self.fields)

    def extend(self, name: str, fields: Sequence[Field], **kw) -> Layout:
        """A layout whose first fields are this one's (same indices), then ``fields``."""
        return Layout(name, (*self.fields, *fields), **kw)

    # --- sizes and offsets ----------------------------------------------------------------
    def sizes(self, dims: Mapping[str, int]) -> dict[str, int]:
        out = {}
        for f in self.fields:
            size = f.size if isinstance(f.size, int) else eval(f.size, {"__builtins__": {}}, dict(dims))
            if int(size) != size or size < 0:
                raise ValueError(f"{self.name}.{f.name}: size {f.size!r} = {size} with {dims}")
            out[f.name] = int(size)
        return out

    def head(self) -> int:
        """Length of the table at the head of a packed array (0 without a table)."""
        return len(self.fields) + 2 if self.table else 0

    def offsets(self, dims: Mapping[str, int]) -> np.ndarray:
        """Start of every field and the end of the array (F + 1 entries, absolute)."""
        starts = np.cumsum([self.head(), *self.sizes(dims).values()])
        return starts.astype(np.float64)

    def size(self, dims: Mapping[str, int]) -> int:
        return int(self.offsets(dims)[-1])

    # --- packing -----------------------------------------------------------------------------
    def pack(self, dims: Mapping[str, int], values: Mapping[str, object]) -> np.ndarray:
        """Named values -> the flat array (table, then fields); every size is asserted."""
        sizes = self.sizes(dims)
        unknown = sorted(set(values) - set(sizes))
        assert not unknown, f"{self.name}: unknown fields {unknown}"
        off = self.offsets(dims)
        out = np.empty(int(off[-1]))
        if self.table:
            out[0] = float(self.signature)
            out[1:self.head()] = off
        for k, f in enumerate(self.fields):
            if f.name in values:
                v = np.asarray(values[f.name], dtype=np.float64).ravel()
            else:
                assert f.default is not None, f"{self.name}: no value for field '{f.name}'"
                v = np.full(sizes[f.name], f.default)
            assert v.size == sizes[f.name], (
                f"{self.name}.{f.name}: {v.size} values, the layout declares {f.size!r} = "
                f"{sizes[f.name]}")
            out[int(off[k]):int(off[k + 1])] = v
        assert out.size == self.size(dims), f"{self.name}: packed {out.size} values"
        return out

    def unpack(self, arr: np.ndarray, dims: Mapping[str, int] | None = None) -> dict[str, np.ndarray]:
        """The flat array -> {name: view}; checks the table (and ``dims``, if given)."""
        self.check(arr, dims)
        off = arr[1:self.head()].astype(int) if self.table else self.offsets(dims).astype(int)
        return {f.name: arr[off[k]:off[k + 1]] for k, f in enumerate(self.fields)}

    def check(self, arr: np.ndarray, dims: Mapping[str, int] | None = None) -> None:
        """Raise ``ValueError`` unless ``arr`` was packed for this layout (and ``dims``)."""
        if self.table:
            if arr.size < self.head() or arr[0] != self.signature:
                raise ValueError(f"array was not packed for layout {self.name}")
            if arr[self.head() - 1] != arr.size:
                raise ValueError(f"{self.name}: table says {arr[self.head() - 1]:.0f} values, "
                                 f"the array has {arr.size}")
        if dims is not None:
            if arr.size != self.size(dims):
                raise ValueError(f"{self.name}: {arr.size} values, {self.size(dims)} declared")
            if self.table and not np.array_equal(arr[1:self.head()], self.offsets(dims)):
                raise ValueError(f"{self.name}: offset table does not match {dict(dims)}")

    # --- diagnostics ---------------------------------------------------------------------
    def names(self, dims: Mapping[str, int]) -> tuple[str, ...]:
        """One name per value: ``labels`` if declared, else ``name`` or ``name_1..name_k``."""
        sizes = self.sizes(dims)
        out: list[str] = []
        for f in self.fields:
            k = sizes[f.name]
            if f.labels is not None:
                assert len(f.labels) == k, f"{self.name}.{f.name}: {len(f.labels)} labels for {k}"
                out += f.labels
            else:
                out += [f.name] if f.size == 1 else [f"{f.name}_{i + 1}" for i in range(k)]
        return tuple(out)


#: what :func:`.dispatch.controller_step` and the controller kernels return
STATUS_OK = 0
STATUS_UNKNOWN_KIND = 1
STATUS_BAD_LAYOUT = 2  # p or s not packed for the kernel's layout (e.g. a stale numba cache)


@njit(cache=True)
def packed_for(p, s, p_signature, s_signature):
    """Whether ``p`` and ``s`` carry the signatures of the layouts a kernel was compiled for."""
    return p[0] == p_signature and s[0] == s_signature


# --- accessors for kernels (k: a field index, e.g. ``P.theta_max``) ---------------------------
@njit(cache=True)
def at(a, k):
    """Index in ``a`` of the first value of field ``k``: read ``a[at(a, k) + i]``."""
    return int(a[1 + k])


@njit(cache=True)
def view(a, k):
    """Field ``k`` of a packed array, as a view (writeable for the state).

    A view costs a reference-count update at creation and release (an atomic operation,
    ~10 ns): use it to hand a block to another kernel, index through :func:`at` in loops.
    """
    return a[int(a[1 + k]):int(a[2 + k])]


@njit(cache=True)
def value(a, k):
    """The first (for a scalar field: the only) value of field ``k``."""
    return a[int(a[1 + k])]


@njit(cache=True)
def flag(a, k):
    """A switch field (packed as 0.0 / 1.0) as a bool."""
    return a[int(a[1 + k])] > 0.0


# --- shared by every compiled controller -------------------------------------------------------
#: the shared parameter header: the first fields of every controller's parameter layout
HEADER = (
    Field("n", 1, "number of thrusters"),
    Field("sample_time", 1, "controller sample time Ts, s"),
    Field("kinematic_gains", 3, "gains of e1, e2, e3 in Eqs. 5-7 (ControlContext.k1, k3, k5)"),
    Field("cos_guard", 1, "floor on |cos psi| in Eqs. 5-6"),
    Field("plant", 9, "nominal plant, vehicle.PLANT_FIELDS order"),
    Field("theta_max", "n", "thrust limit per thruster, N"),
    Field("g_pinv", "3 * n", "G^+ (n x 3, row major)"),
    Field("g", "3 * n", "G (3 x n, row major)"),
    Field("kinematic_options", 4, "saturation of the e1, e2, e3 terms (0: off), then the law "
          "(0: Eqs. 5-6 as printed, 1: rotation form)"),
    Field("diag_offsets", "nd + 1", "start of every diagnostic field in diag, then its length"),
)
#: the shared kinematic state (:func:`.kinematic.kinematic_step`): first in every state layout
KINEMATIC_STATE = (
    Field("prev_velocity", 3, "measured body velocity at the previous sample", default=0.0),
    Field("has_prev", 1, "1 once there is a previous sample (0: first sample)", default=0.0),
)
HEADER_LAYOUT = Layout("HeaderParam", HEADER)
KINEMATIC_LAYOUT = Layout("KinematicState", KINEMATIC_STATE)
#: indices valid in every controller's p and s
HP = HEADER_LAYOUT.Index
KS = KINEMATIC_LAYOUT.Index


# --- diagnostics: ``diag`` has no table, its offsets are the header's ``diag_offsets`` ----------
@njit(cache=True)
def diag_at(p, k):
    """Index in ``diag`` of the first value of diagnostic field ``k``."""
    return int(p[int(p[1 + HP.diag_offsets]) + k])


@njit(cache=True)
def put(diag, p, k, x):
    """diag field ``k`` (a scalar) = ``x``."""
    diag[diag_at(p, k)] = x


@njit(cache=True)
def put_array(diag, p, k, src):
    """diag field ``k`` = the values of the array ``src`` (the field's size)."""
    o = diag_at(p, k)
    for i in range(src.shape[0]):
        diag[o + i] = src[i]


@njit(cache=True)
def put_field(diag, p, k, a, field):
    """diag field ``k`` = field ``field`` of the packed array ``a`` (``p`` or ``s``)."""
    o = diag_at(p, k)
    lo = int(a[1 + field])
    for i in range(int(a[2 + field]) - lo):
        diag[o + i] = a[lo + i]


def controller_layouts(name: str, params: Sequence[Field], state: Sequence[Field],
                       diagnostics: Sequence[Field]) -> tuple[Layout, Layout, Layout]:
    """(parameters, state, diagnostics) of a compiled controller, header and kinematic first."""
    return (HEADER_LAYOUT.extend(f"{name}Param", params),
            KINEMATIC_LAYOUT.extend(f"{name}State", state),
            Layout(f"{name}Diag", diagnostics, table=False))
