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
        ("controller", f"{s['controller']['type']} ({s['controller']['cost']}), solver {s['solver']}"),
    ]
    return rows


__all__ = ["table_rows"]
