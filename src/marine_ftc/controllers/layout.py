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


# --- baseline ---------------------------------------------------------------------------------
BASELINE_PARAMS, BASELINE_STATE, BASELINE_DIAG = controller_layouts(
    "Baseline",
    params=(Field("velocity_gain", 3, "K_v, 1/s"),
            Field("model_compensation", 1, "add the nominal f_hat(Y)"),
            Field("integral_gain", 3, "K_i, 1/s^2"),
            Field("integral_limit", 1, "clamp on |int Y_e dt|, m"),
            Field("freeze_when_saturated", 1, "conditional-integration anti-windup")),
    state=(Field("integral", 3, "int Y_e dt, m", default=0.0),
           Field("saturated", 1, "1 if a thruster saturated at the last sample", default=0.0)),
    diagnostics=(Field("tau", 3, labels=("tau_u", "tau_v", "tau_r")),
                 Field("y_d", 3, labels=("u_d", "v_d", "r_d"))),
)

# --- AOFC ---------------------------------------------------------------------------------------
AOFC_N_REGRESSORS = 4
AOFC_PARAMS, AOFC_STATE, AOFC_DIAG = controller_layouts(
    "AOFC",
    params=(Field("surface_gain", 3, "K = diag(k_s), 1/s"),
            Field("rho0", 1, "lower bound of lambda_min(G zeta G^T)"),
            Field("boundary_layer", 1, "eps, m/s"),
            Field("adaptation_rate", 4, "gamma_j"),
            Field("leakage", 4, "sigma_j"),
            Field("model_compensation", 1, "add the nominal f_hat(Y)")),
    state=(Field("k_hat", 4, "adaptive gains k_hat_j, N"),
           # scratch (not state): lets a step allocate nothing
           Field("scratch_kin", 15, "kinematic outputs", default=0.0),
           Field("scratch_acc", 3, "accelerations", default=0.0),
           Field("scratch_f", 3, "f_hat", default=0.0),
           Field("scratch_tau", 3, "tau_n", default=0.0)),
    diagnostics=(Field("k_hat", 4, labels=tuple(f"k_hat_{j}" for j in range(4))),
                 Field("kappa_hat"), Field("s_norm"),
                 Field("tau", 3, labels=("tau_u", "tau_v", "tau_r"))),
)

# --- PEFC / PFC / PEFC-FA ----------------------------------------------------------------------
#: repair switches in RepairsConfig, packed as fields ``sw_<name>`` (docs/interpretation.md)
PEFC_SWITCHES = ("up_sign", "delta_force_domain", "leakage_sign", "fault_drive_sign",
                 "zeta_hat_bounds", "robust_term_sign", "observer_applied_input",
                 "observer_lumped_f", "observer_substeps", "observer_antiwindup",
                 "virtual_input_clip", "exact_projection_inverse", "observer_h_bound",
                 "compensation_filter")
PEFC_PARAMS, PEFC_STATE, PEFC_DIAG = controller_layouts(
    "PEFC",
    params=(
        # observer (Eqs. 22-24) and Levant's differentiator (Lemma 1)
        Field("obs_b", 3, "E = diag(b), Eq. 22"), Field("obs_eps", 3, "eps_i, Eq. 23"),
        Field("obs_gamma", 3, "switching gains, Eq. 23"), Field("obs_eta", 1, "Eq. 22"),
        Field("obs_zeta", 1, "H_hat rate, Eq. 24"), Field("obs_substeps", 1, "sub-steps (R9)"),
        Field("lev_L", 1), Field("lev_lambda1", 1), Field("lev_lambda0", 1),
        # control law (Eq. 44) and MLP (Eq. 46)
        Field("delta", 3, "delta_1..3, Eq. 44"), Field("mlp_a", 3, "a_i, Eq. 46"),
        Field("mlp_chi", 3, "chi_i, Eq. 46"),
        # event trigger (Eqs. 47-48)
        Field("trig_enabled"), Field("trig_d"), Field("trig_m"), Field("trig_vector"),
        Field("trig_relative_to_held"),
        *(Field(f"sw_{name}") for name in PEFC_SWITCHES),
        Field("fault_compensation", 1, "keep the -G+ G zeta_hat / sigma term of Eq. 44"),
        Field("d_hat_limit", 3, "R10"), Field("lev_implicit", 1, "implicit differentiator"),
        Field("h_leakage", 1, "R13 (0 as printed)"), Field("h_max", 1, "R13 (inf as printed)"),
        Field("filter_time_constant", 1, "R14, s"),
        # RBF (Eq. 40)
        Field("rbf_n_centres"), Field("rbf_width"), Field("rbf_centres", "3 * nc"),
        # per thruster
        Field("sigma", "n", "Eqs. 17, 44"), Field("fault_gamma", "n", "gamma_i, Eq. 45"),
        Field("fault_psi", "n", "psi_i, Eq. 45"),
        # PEFC-FA (docs/pefc_fa.md)
        Field("fa_identification"), Field("fa_allocation"), Field("fa_dead_latch"),
        Field("fa_observer_uses_identified"), Field("fa_forgetting"), Field("fa_p0"),
        Field("fa_p_max"), Field("fa_bias_scale"), Field("fa_zeta_dead"),
        Field("fa_latch_samples"), Field("fa_commanded_min"),
        Field("fa_priority", 3, "axes 0 surge, 1 sway, 2 yaw, highest first"),
        Field("fa_zeta_floor"), Field("fa_l2_weight"), Field("fa_bias_limit"),
        Field("fa_excitation_min"),
    ),
    state=(
        Field("y_hat", 3, "observer's Y_hat (Eq. 21)", default=0.0),
        Field("d_hat", 3, "D_hat (Eq. 23)", default=0.0),
        Field("h_hat", 1, "H_hat (Eq. 24)", default=0.0),
        Field("lev_z0", 3, "differentiator z0 per axis", default=0.0),
        Field("lev_z1", 3, "differentiator z1 per axis", default=0.0),
        Field("theta_hat", 3, "MLP Theta_hat (Eq. 46)"),
        Field("d_mean", 3, "mean D_hat over the previous sample", default=0.0),
        Field("d_filt", 3, "low-passed D_hat (R14)", default=0.0),
        Field("zeta_hat", "n", "fault factors (Eq. 45)"),
        Field("theta_held", "n", "virtual input held by the trigger", default=0.0),
        Field("applied", "n", "applied (saturated) command", default=0.0),
        Field("rls_theta", "m", "PEFC-FA: effectiveness (n) and bias (3)"),
        Field("rls_P", "m * m", "PEFC-FA: RLS covariance"),
        Field("latch_count", "n", "PEFC-FA: samples below zeta_dead", default=0.0),
        Field("latched", "n", "PEFC-FA: 1 for a thruster dropped as dead", default=0.0),
        Field("applied_before", "n", "PEFC-FA: applied command one sample earlier", default=0.0),
    ),
    diagnostics=(
        Field("D_hat", 3, labels=("D_hat_u", "D_hat_v", "D_hat_r")), Field("H_hat"),
        Field("Theta_hat", 3), Field("phi"), Field("n_events"), Field("allocation_status"),
        Field("zeta_hat", "n"), Field("theta_virtual", "n"), Field("law", "n"),
        Field("event", "n"), Field("zeta_id", "n"), Field("latched", "n"),
    ),
)
