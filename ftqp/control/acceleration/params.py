"""Settings of the acceleration-level controller (issue 14 §1), with their units and defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftqp.errors import ConfigError


@dataclass(frozen=True)
class AccelerationParams:
    """The acceleration-level controller's settings (each field's comment gives its unit and
    default; the config's ``controller:`` fields of :data:`ftqp.experiment.config.controller.ACCELERATION_ONLY`
    map onto them); checked on construction (a ConfigError at ``controller.<field>``)."""

    #: ``qp`` (with the fault term) or ``minimum_norm`` (the same QP without it)
    type: str = "qp"
    #: control period (s); the plant runs the controller every dt (zero-order hold in between)
    dt: float = 0.002
    #: physics step (s) the period is made of (None: dt, the controller at the physics rate)
    timestep: float | None = None
    #: default task gains: K_p (1/s²), K_d (1/s; None: 2√K_p, critically damped)
    kp: float = 100.0
    kd: float | None = None
    #: contact drift gain K_c (1/s): J_c v̇ + J̇_c v = −K_c J_c v
    contact_gain: float = 50.0
    #: the time constant (s) of a locked joint's hold v̇_i = −v_i / lock_time (None: dt)
    lock_time: float | None = None
    #: fault term: weight w, and the gains of ÿ_ref = −K_d ẏ − K_p y (K_d None: 2√K_p)
    gain: float = 1.0
    fault_kp: float = 25.0
    fault_kd: float | None = None
    #: regularisation ½ w_a ‖v̇‖² (s⁴/m² per unit) and ½ w_f ‖λ‖² (1/N²): keeps the QP strictly
    #: convex and picks the least-norm force distribution among the contact points
    reg_acceleration: float = 1e-6
    reg_force: float = 1e-5
    #: weight of the hard non-contact tasks when even s = 0 is infeasible (controller module text)
    relax_weight: float = 1.0
    #: weight of the contacts' and braked joints' rows at the last stage, when even the contacts
    #: and limits admit no step (controller module text): large, the feet kept as well as they can
    contact_relax_weight: float = 1e4
    #: keep the fault term after a failure is known (``fail_joint``)? The term prepares the robot
    #: for a failure; once one has happened the controller's job is to survive it, and the term,
    #: driving f down through a passive or braked link, threw the humanoid over in 2 of 4 reach
    #: failures that minimum norm survived (issue 15's closing note). Default False: from the
    #: detection on the QP is minimum norm (f is still reported).
    fault_after_failure: bool = False
    solver: str | None = None
    #: (linear m/s, angular rad/s) in the base frame, or None
    base_velocity_limit: tuple[float, float] | None = None
    #: ω (1/s) of the critically damped approach to a joint limit, and to the CoM support's edge
    #: (:mod:`.bounds`; ``docs/math.md`` § "Acceleration level" 4)
    limit_omega: float = 20.0
    #: δ (rad, or m for a slide) inside each joint limit the damped approach aims at (at most a
    #: quarter of the range): MuJoCo's soft contacts move stance-leg joints ~1e-5 from the QP's v̇,
    #: so a joint brought to rest exactly at its limit passes it in the physics
    limit_margin: float = 1e-3
    com_limit_omega: float = 5.0
    joint_limits: bool = True
    #: the plant integrates joint damping implicitly, as MuJoCo's Euler and implicit integrators
    #: do (the model's integrator is read): M carries h·D, h = timestep (:mod:`.dynamics`)
    implicit_damping: bool = True
    velocity_limits: bool = True
    objective: str = "minimize"

    def __post_init__(self):
        if self.type not in ("qp", "minimum_norm"):
            raise ConfigError(f"got {self.type!r}; allowed: qp, minimum_norm", field="controller.type")
        if not isinstance(self.fault_after_failure, bool):
            raise ConfigError(
                f"got {self.fault_after_failure!r}; allowed: true, false", field="controller.fault_after_failure"
            )
        if self.objective != "minimize":
            raise ConfigError("the acceleration level minimises the fault measure only", field="controller.objective")
        for name in (
            "dt",
            "kp",
            "contact_gain",
            "fault_kp",
            "reg_acceleration",
            "reg_force",
            "gain",
            "relax_weight",
            "contact_relax_weight",
            "limit_omega",
            "limit_margin",
            "com_limit_omega",
        ):
            x = getattr(self, name)
            ok = math.isfinite(x) and (x > 0 if name in ("dt", "reg_acceleration", "reg_force") else x >= 0)
            if not ok:
                raise ConfigError(
                    f"got {x}; allowed: a finite number {'> 0' if name == 'dt' else '>= 0'}", field=f"controller.{name}"
                )
        for name in ("timestep", "kd", "fault_kd", "lock_time"):
            x = getattr(self, name)
            if x is not None and not (math.isfinite(x) and x > 0 if name in ("timestep", "lock_time") else x >= 0):
                raise ConfigError(f"got {x}; allowed: a finite number > 0, or null", field=f"controller.{name}")
        if self.timestep is not None:
            k = self.dt / self.timestep
            if abs(k - round(k)) > 1e-6 or round(k) < 1:
                raise ConfigError(
                    f"dt = {self.dt} s is not a multiple of timestep = {self.timestep} s", field="controller.dt"
                )

    def task_kd(self, kp: float) -> float:
        """The critically damped K_d = 2√K_p of a task with only K_p given."""
        return 2.0 * math.sqrt(kp)


__all__ = ["AccelerationParams"]
