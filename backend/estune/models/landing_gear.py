"""Aircraft landing gear on a drop-test rig (SPEC §1.6, thesis §3.6 and chapter 6).

Three bodies: the sprung mass (vertical coordinate ``z`` of the strut pivot; its horizontal
motion is held by the rig), the strut (length ``L``, angle ``theta`` from the vertical, mass
``m_b`` at its midpoint with inertia ``I_b``) and the wheel (hub at the strut end, mass ``m_w``,
spin ``phi``, radius ``R``, inertia ``J``). A rotational spring ``k`` (neutral angle
``theta0``) and damper ``b`` act at the pivot. The ground pushes on the tyre with the normal
force ``F_z`` (vertical spring–damper of the tyre deflection) and the drag ``F_b = μ(λ) F_z``
(Burckhardt, :func:`estune.models.tyres.burckhardt`).

The equations of motion are derived ONCE, symbolically, from the Lagrangian (``_lagrange``):
``d/dt ∂L/∂q̇ − ∂L/∂q = Q`` with CasADi ``jtimes``/``gradient``; ``rhs`` solves the mass matrix
for ``q̈`` and the identification regressor (``regressor``) differentiates the residual of the
same equations with respect to ``Θ = [M1, M2, M3, k, b]``. Nothing is typed in by hand twice,
which is how the sign and factor-½ errors of the thesis's printed equations (SPEC erratum) are
avoided: e.g. the coupling term of the z equation is ``+(M3/2)(θ̈ sinθ + θ̇² cosθ)``.

Geometry (x ≡ 0 held by the rig; z up, ground at z = 0; φ > 0 rolls the wheel towards +x):
strut midpoint ``(−L/2 sinθ, z − L/2 cosθ)``, hub ``(−L sinθ, z − L cosθ)``, contact point
``R`` below the hub. The braking force ``F_b`` acts on the tyre towards −x (a drag when
positive), so ``J φ̈ + c φ̇ = F_b R − T`` comes out of the virtual work of the contact force.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field

from ..analysis.differentiate import derivative
from .base import Model, ModelParams, Var
from .tyres import BurckhardtParams, burckhardt

#: identified combined parameters, in the order of the regressor's columns
PARAMETER_NAMES: tuple[str, ...] = ("M1", "M2", "M3", "k", "b")
PARAMETER_UNITS: dict[str, str] = {"M1": "kg", "M2": "kg m^2", "M3": "kg m", "k": "N m/rad",
                                   "b": "N m s/rad"}
#: physical constants that enter the Lagrangian
_PHYSICAL = ("m", "m_b", "m_w", "I_b", "L", "J", "k", "b", "c", "theta0", "g")


class LandingGearParams(ModelParams):
    """Physical constants. The defaults give the SPEC's combined values exactly:
    ``M1 = m + m_b + m_w = 10 200 kg``, ``M2 = I_b + (m_b/4 + m_w) L² = 126 kg m²``,
    ``M3 = (m_b + 2 m_w) L = 150 kg m``; the strut is close to a uniform bar
    (``m_b L²/12 = 11.7 kg m²`` against ``I_b = 11``)."""

    m: float = Field(10145.0, gt=0, description="sprung mass carried by this gear [kg]")
    m_b: float = Field(35.0, ge=0, description="strut mass, at its midpoint [kg]")
    m_w: float = Field(20.0, ge=0, description="wheel + tyre + brake mass [kg]")
    I_b: float = Field(11.0, ge=0, description="strut inertia about its midpoint [kg m^2]")
    L: float = Field(2.0, gt=0, description="strut length, pivot to hub [m]")
    R: float = Field(0.4, gt=0, description="unloaded tyre radius [m]")
    J: float = Field(2.0, gt=0, description="wheel spin inertia [kg m^2]")
    c: float = Field(2.0, ge=0, description="wheel bearing viscous friction [N m s/rad]")
    k: float = Field(450e3, ge=0, description="rotational spring at the pivot [N m/rad]")
    b: float = Field(90e3, ge=0, description="rotational damper at the pivot [N m s/rad]")
    theta0: float = Field(0.3, description="neutral angle of the spring [rad]")
    k_t: float = Field(1.5e6, ge=0, description="tyre vertical stiffness [N/m]")
    c_t: float = Field(4.0e3, ge=0, description="tyre vertical damping [N s/m]")
    #: the damping fades in over the first millimetres of deflection (tanh(δ/δ_c)), so that
    #: F_z is continuous at touchdown instead of jumping by c_t times the sink rate
    delta_c: float = Field(0.005, gt=0, description="deflection scale of the tyre damping [m]")
    g: float = Field(9.81, gt=0, description="gravity [m/s^2]")
    burckhardt: BurckhardtParams = Field(default_factory=BurckhardtParams,
                                         description="tyre–ground friction (dry asphalt)")
    #: floor of the slip reference speed: keeps λ finite when hub and tread are both at rest
    v_min: float = Field(0.5, gt=0, description="slip reference speed floor [m/s]")

    def combined(self) -> dict[str, float]:
        """The identifiable combinations ``Θ = [M1, M2, M3, k, b]``."""
        return {
            "M1": self.m + self.m_b + self.m_w,
            "M2": self.I_b + (self.m_b / 4 + self.m_w) * self.L**2,
            "M3": (self.m_b + 2 * self.m_w) * self.L,
            "k": self.k,
            "b": self.b,
        }


# ---- the Lagrangian, once --------------------------------------------------------------------
def _lagrange_sx(par: dict[str, Any]) -> tuple[ca.SX, tuple[ca.SX, ...]]:
    """Build the residual of the equations of motion on fresh symbols.

    Returns ``(e, (q, qd, qdd, Fz, Fb, T, R))`` with ``e`` (3×1) linear in ``q̈`` and in the
    constants. ``par`` holds numbers or SX symbols for every name in ``_PHYSICAL``.
    """
    q = ca.SX.sym("q", 3)  # z, theta, phi
    qd = ca.SX.sym("qd", 3)
    qdd = ca.SX.sym("qdd", 3)
    Fz, Fb, T = ca.SX.sym("Fz"), ca.SX.sym("Fb"), ca.SX.sym("T")
    z, th = q[0], q[1]
    m, m_b, m_w, I_b, L = (par[n] for n in ("m", "m_b", "m_w", "I_b", "L"))
    J, k, b, c, th0, g = (par[n] for n in ("J", "k", "b", "c", "theta0", "g"))

    # positions (x, z) of the body mass centres; velocities by differentiating them
    p_s = ca.vertcat(0, z)
    p_b = ca.vertcat(-L / 2 * ca.sin(th), z - L / 2 * ca.cos(th))
    p_w = ca.vertcat(-L * ca.sin(th), z - L * ca.cos(th))
    v_s, v_b, v_w = (ca.jtimes(p, q, qd) for p in (p_s, p_b, p_w))
    kinetic = (0.5 * m * ca.sumsqr(v_s) + 0.5 * m_b * ca.sumsqr(v_b) + 0.5 * I_b * qd[1] ** 2
               + 0.5 * m_w * ca.sumsqr(v_w) + 0.5 * J * qd[2] ** 2)
    potential = g * (m * p_s[1] + m_b * p_b[1] + m_w * p_w[1]) + 0.5 * k * (th - th0) ** 2
    lag = kinetic - potential

    dL_dqd = ca.gradient(lag, qd)
    ddt_dL_dqd = ca.jtimes(dL_dqd, q, qd) + ca.jtimes(dL_dqd, qd, qdd)
    dL_dq = ca.gradient(lag, q)

    # generalised forces by virtual work: the contact force (−Fb, Fz) acts at the tread point
    # whose velocity includes the spin (−R φ̇ horizontally); damper and bearing are viscous
    R = ca.SX.sym("R_contact")  # the contact radius drops out of every generalised force but φ's
    p_c = ca.vertcat(-L * ca.sin(th), z - L * ca.cos(th) - R)
    v_c = ca.jtimes(p_c, q, qd) + ca.vertcat(-R * qd[2], 0)
    Q_contact = ca.jacobian(v_c, qd).T @ ca.vertcat(-Fb, Fz)
    Q = Q_contact + ca.vertcat(0, -b * qd[1], -c * qd[2] - T)
    e = ddt_dL_dqd - dL_dq - Q
    return e, (q, qd, qdd, Fz, Fb, T, R)


@lru_cache(maxsize=32)
def _equations(values: tuple[float, ...]) -> ca.Function:
    """``eom(q, qd, qdd, Fz, Fb, T, R) -> e`` for numeric constants (cached per parameter set)."""
    e, args = _lagrange_sx(dict(zip(_PHYSICAL, values, strict=True)))
    return ca.Function("landing_gear_eom", list(args), [e],
                       ["q", "qd", "qdd", "Fz", "Fb", "T", "R"], ["e"])


@lru_cache(maxsize=8)
def _regressor_function(L: float, theta0: float, g: float) -> ca.Function:
    """``reg(q, qd, qdd, Fz, Fb, m_w) -> (Phi (2×5), F (2))`` of the z and θ equations.

    The Lagrangian is built with Θ as symbols: ``m_b = M3/L − 2 m_w``, ``m = M1 − m_b − m_w``,
    ``I_b = M2 − (m_b/4 + m_w) L²``. ``m_w`` stays a symbol to show (in the tests) that it drops
    out: only the combinations are identifiable. ``Phi = ∂r/∂Θ`` and ``F = −r(Θ = 0)``.
    """
    theta = ca.SX.sym("Theta", len(PARAMETER_NAMES))
    M1, M2, M3, k, b = (theta[i] for i in range(len(PARAMETER_NAMES)))
    m_w = ca.SX.sym("m_w")
    m_b = M3 / L - 2 * m_w
    par = {"m": M1 - m_b - m_w, "m_b": m_b, "m_w": m_w, "I_b": M2 - (m_b / 4 + m_w) * L**2,
           "L": L, "J": 1.0, "k": k, "b": b, "c": 0.0, "theta0": theta0, "g": g}
    e, (q, qd, qdd, Fz, Fb, T, R) = _lagrange_sx(par)
    r = e[0:2]  # the z and θ equations; the wheel equation carries J, c, not Θ
    Phi = ca.jacobian(r, theta)
    F = -ca.substitute(r, theta, ca.DM.zeros(theta.shape))
    if ca.depends_on(Phi, theta):
        raise RuntimeError("landing gear: the z/θ equations are not linear in Θ")
    if ca.depends_on(ca.vertcat(ca.vec(Phi), F), ca.vertcat(T, R)):
        raise RuntimeError("landing gear: the z/θ equations depend on the wheel torque/radius")
    return ca.Function("landing_gear_regressor", [q, qd, qdd, Fz, Fb, m_w], [Phi, F],
                       ["q", "qd", "qdd", "Fz", "Fb", "m_w"], ["Phi", "F"])


# ---- tyre forces ------------------------------------------------------------------------------
def _smooth_abs(a: Any, eps: float) -> Any:
    return ca.sqrt(a**2 + eps**2)


def _smooth_max(a: Any, b: Any, eps: float) -> Any:
    return 0.5 * (a + b + ca.sqrt((a - b) ** 2 + eps**2))


class LandingGear(Model):
    """Landing gear drop test: vertical sprung mass, strut angle with spring and damper, wheel
    spin; tyre normal force from deflection and rate, Burckhardt braking force."""

    name = "landing_gear"
    title = "Aircraft landing gear (drop test)"
    description = ("Sprung mass, strut and wheel on a drop-test rig (horizontal motion held); "
                   "equations of motion derived from the Lagrangian with CasADi.")
    states = (
        Var("z", "m", nominal=1.0, description="height of the strut pivot above the ground"),
        Var("theta", "rad", -1.5, 1.5, nominal=0.3, description="strut angle from the vertical"),
        Var("phi", "rad", nominal=10.0, description="wheel spin angle"),
        Var("zdot", "m/s", nominal=1.0, description="vertical velocity of the sprung mass"),
        Var("thetadot", "rad/s", nominal=1.0, description="strut angular velocity"),
        Var("phidot", "rad/s", nominal=100.0, description="wheel spin rate (>0 rolls to +x)"),
    )
    inputs = (Var("T", "N m", nominal=1000.0, description="braking torque on the wheel"),)
    outputs = (
        Var("z", "m", description="pivot height (rig displacement transducer)"),
        Var("theta", "rad", description="strut angle (from the hub displacement)"),
        Var("phi", "rad", description="wheel angle (encoder)"),
        Var("zdot", "m/s", description="vertical velocity of the sprung mass"),
        Var("thetadot", "rad/s", description="strut angular velocity"),
        Var("phidot", "rad/s", description="wheel spin rate (encoder)"),
        Var("zddot", "m/s^2", description="vertical acceleration of the sprung mass "
            "(accelerometer)"),
        Var("Fz", "N", description="ground normal force (platform load cell)"),
        Var("Fb", "N", description="ground drag force, positive towards −x (load cell)"),
    )
    Params = LandingGearParams
    continuous = True
    default_Ts = 1e-3
    #: explicit RK4 is accurate in free flight; in contact the regularised friction is stiff
    #: (rates ~1e5 1/s with v_min = 0.5 m/s), so the drop-test simulator integrates with CVODES
    default_substeps = 4

    p: LandingGearParams

    # ---- pieces ------------------------------------------------------------------------------
    @property
    def true_parameters(self) -> dict[str, float]:
        """Θ of these constants, by name (``PARAMETER_NAMES``)."""
        return self.p.combined()

    parameter_names: ClassVar[tuple[str, ...]] = PARAMETER_NAMES
    parameter_units: ClassVar[dict[str, str]] = PARAMETER_UNITS
    #: equations per sample in ``regressor`` (the z and θ rows, interleaved per sample)
    regressor_rows_per_sample: ClassVar[int] = 2
    #: measured signals whose steps spoil central differences (the LS option
    #: ``regressor.exclude_force_steps_s`` leaves out the samples next to them)
    regressor_step_signals: ClassVar[tuple[str, ...]] = ("Fz", "Fb")

    def _eom(self) -> ca.Function:
        p = self.p
        return _equations(tuple(float(getattr(p, n)) for n in _PHYSICAL))

    def hub_height(self, x: ca.SX) -> ca.SX:
        return x[0] - self.p.L * ca.cos(x[1])

    def ground_forces(self, x: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(F_z, F_b, λ)`` at state x. ``F_z = k_t δ + c_t δ̇`` while the tyre is deflected
        (never pulling); ``λ = (ẋ_w − R φ̇) / v_ref`` with ``v_ref`` a smooth
        ``max(|ẋ_w|, |R φ̇|, v_min)``, clipped to [−1, 1]: the braking slip of SPEC §1.6, bounded
        so that a wheel spinning over the stationary hub (ẋ_w ≈ 0) gives |λ| ≈ 1."""
        p = self.p
        th, thd, phd = x[1], x[4], x[5]
        delta = p.R - self.hub_height(x)
        delta_dot = -(x[3] + p.L * ca.sin(th) * thd)
        damping = p.c_t * ca.tanh(delta / p.delta_c) * delta_dot
        Fz = ca.if_else(delta > 0, ca.fmax(0, p.k_t * delta + damping), 0)
        xw_dot = -p.L * ca.cos(th) * thd
        tread = p.R * phd
        eps = 1e-3
        v_ref = _smooth_max(_smooth_max(_smooth_abs(xw_dot, eps), _smooth_abs(tread, eps), eps),
                            p.v_min, eps)
        lam = ca.fmin(1, ca.fmax(-1, (xw_dot - tread) / v_ref))
        Fb = burckhardt(lam, p.burckhardt) * Fz
        return Fz, Fb, lam

    # ---- Model contract ----------------------------------------------------------------------
    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        q, qd = x[0:3], x[3:6]
        Fz, Fb, _ = self.ground_forces(x)
        qdd = ca.SX.sym("qdd_tmp", 3)
        e = self._eom()(q, qd, qdd, Fz, Fb, u[0], self.p.R)
        # e is linear in q̈: e = M q̈ + h, so q̈ = −M⁻¹ h (solved, not inverted)
        M = ca.jacobian(e, qdd)
        h = ca.substitute(e, qdd, ca.DM.zeros(3))
        M = ca.substitute(M, qdd, ca.DM.zeros(3))
        return ca.vertcat(qd, ca.solve(M, -h))

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        Fz, Fb, _ = self.ground_forces(x)
        return ca.vertcat(x, self.rhs(x, u)[3], Fz, Fb)

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        Fz, Fb, lam = self.ground_forces(x)
        return {"slip": lam, "Fz": Fz, "Fb": Fb, "hub_height": self.hub_height(x)}

    # ---- identification ----------------------------------------------------------------------
    def regressor_functions(self) -> ca.Function:
        return _regressor_function(float(self.p.L), float(self.p.theta0), float(self.p.g))

    def regressor_sample_index(self, T: int) -> np.ndarray:
        """Samples that have a regressor row pair: 1 … T−2 (central differences)."""
        return np.arange(1, T - 1)

    def regressor(self, dataset: Any, acceleration: str = "central_difference",
                  differentiator: str = "central_difference", savgol_window_s: float = 0.01,
                  savgol_order: int = 3) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi (2T'×5), F (2T'))`` from measured angle, velocities and ground forces.

        Accelerations are ``q̈_k = (q̇_{k+1} − q̇_{k−1}) / (2Δt)`` (SPEC §1.6). With
        ``acceleration="accelerometer"`` the sprung-mass z̈ is the measured ``zddot`` instead
        (the rig's accelerometer, thesis §6.2). ``differentiator="savitzky_golay"`` replaces
        the central differences of the velocities by the slope of a local polynomial over
        ``savgol_window_s`` (a departure from SPEC, see :mod:`estune.analysis.differentiate`).
        T' = T − 2 and rows ``2j, 2j+1`` are the z and θ equations of sample ``j + 1``.
        Non-finite measurements give non-finite rows (the estimators skip and flag them).
        """
        if acceleration not in ("central_difference", "accelerometer"):
            raise ValueError("acceleration: must be 'central_difference' or 'accelerometer', "
                             f"got {acceleration!r}")
        from estune.data.binding import select

        need = ["theta", "zdot", "thetadot", "Fz", "Fb"]
        if acceleration == "accelerometer":
            need.append("zddot")
        # only the channels the regression uses: a rig without a wheel encoder still fits
        Z = select(self, dataset, "outputs", need)
        col = {n: Z[:, j] for j, n in enumerate(need)}
        T = Z.shape[0]
        if T < 3:
            raise ValueError("dataset: the regressor needs at least 3 samples")
        dt = float(dataset.dt)
        k = self.regressor_sample_index(T)
        def ddt(v: np.ndarray) -> np.ndarray:
            return derivative(v, dt, differentiator, savgol_window_s, savgol_order)[k]

        zdd = col["zddot"][k] if acceleration == "accelerometer" else ddt(col["zdot"])
        thdd = ddt(col["thetadot"])
        n = len(k)
        zeros = np.zeros(n)
        q = np.vstack([zeros, col["theta"][k], zeros])  # z and φ do not enter the z/θ rows
        qd = np.vstack([col["zdot"][k], col["thetadot"][k], zeros])
        qdd = np.vstack([zdd, thdd, zeros])
        f = self.regressor_functions().map(n)
        Phi, F = f(q, qd, qdd, col["Fz"][k], col["Fb"][k], 0.0)
        Phi = np.asarray(Phi)  # (2, 5n): block j holds sample j
        F = np.asarray(F)  # (2, n)
        Phi = Phi.reshape(2, n, 5).transpose(1, 0, 2).reshape(2 * n, 5)
        F = F.T.reshape(2 * n)
        return Phi, F
