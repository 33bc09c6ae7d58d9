"""Rows of the tables ``ftqp run`` prints for a whole-body run's summary."""

from __future__ import annotations

import math


def table_rows(s: dict) -> list[tuple[str, str]]:
    """(quantity, value) rows of a whole-body run's summary, for ``ftqp run``."""

    def g(v, fmt=".3g"):
        return "n/a" if v is None else format(v, fmt)

    rows = [("worst / mean criterion f", f"{g(s['worst_criterion'], '.4g')} / {g(s['mean_criterion'], '.4g')}")]
    for name, t in s["tasks"].items():
        kind = "hard" if t["hard"] else f"soft w={t['weight']:g}"
        if "max_joint_error" in t:
            val = f"{g(t['max_joint_error'])} (joint)"
        else:
            val = f"{g(t['max_position_error'])} m" + (
                f", {g(t['max_rotation_error'])} rad" if t.get("max_rotation_error") is not None else ""
            )
        rows.append((f"max error {name} ({t['type']}, {kind})", val))
    rows.append(("max contact drift (m)", g(s["max_contact_drift"])))
    if s.get("max_base_tilt") is not None:
        rows.append(
            (
                "base tilt max / at end (deg)",
                f"{math.degrees(s['max_base_tilt']):.2f} / {math.degrees(s['final_base_tilt']):.2f}",
            )
        )
    for i, lim in enumerate(s["limits"]):
        rows.append((f"com_support {i}: least margin (m)", g(lim["min_margin"])))
    rows += [
        ("scaled steps (s < 1) / stuck", f"{s['infeasible_steps']} / {s['stuck_steps']}"),
        ("step time p50 / p99 (µs)", f"{g(s['step_us_p50'], '.1f')} / {g(s['step_us_p99'], '.1f')}"),
    ]
    c = s["controller"]
    if c.get("level") == "acceleration":
        rows.append(("controller", f"{c['type']} (acceleration level), solver {s['solver']}"))
        rows += _torque_rows(s, g)
    else:
        rows.append(("controller", f"{c['type']} ({c['cost']}), solver {s['solver']}"))
    return rows


def _torque_rows(s: dict, g) -> list[tuple[str, str]]:
    """A torque run's rows (ftqp.experiment.contacts): contacts, torques, base, fall."""
    rows = []
    for name, c in s.get("contacts", {}).items():
        rows.append(
            (
                f"contact {name}: least normal force QP / MuJoCo (N)",
                f"{g(c['min_normal_force'])} / {g(c['min_measured_normal_force'])}",
            )
        )
        rows.append(
            (
                f"contact {name}: max |f_t|/f_n (μ {g(c['mu'])}), slip / lift (m)",
                f"{g(c['max_tangential_ratio'])}, {g(c['max_slip'])} / {g(c['max_lift'])}"
                + (" (lifted off)" if c["lifted_off"] else ""),
            )
        )
    rows.append(("max |τ| / limit", g(s.get("max_torque_fraction"))))
    if s.get("base"):
        b = s["base"]
        rows.append(("base drift max / drop (m)", f"{g(b['max_drift'])} / {g(b['max_drop'])}"))
    fell = "no" if not s.get("fell") else f"yes, at t = {g(s['fell_at'])} s: {s['fell_reason']}"
    rows.append(("fell", fell))
    return rows


__all__ = ["table_rows"]
