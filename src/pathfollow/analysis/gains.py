"""Gain conditions of the super-twisting controller (eqs. 27, 34-45) and the
zero dynamics (eqs. 11-13), worked from the derivation rather than the print.

Algebra (paper's notation). With rho = (|eta1|^(1/2) sign(eta1), eta2) and
dxi/dt = sigma*sign(eta1), eq. 31 gives rho_dot = A(sigma) rho / (2|rho1|),
A = [[-k1, 1], [-2 k2 + 2 sigma, 0]] (eq. 34; eq. 32's "-2 k1 rho1" is a
misprint for -2 k2 rho1). With P = [[l1 + l2^2, -l2], [-l2, 1]] (eq. 36),
V1_dot = -rho^T Q rho / (2|rho1|) with Q = -(P A + A^T P)::

    Q11 = 2 (l1 + l2^2) k1 - 4 l2 k2 + 4 l2 sigma
    Q12 = 2 k2 - l2 k1 - l1 - l2^2 - 2 sigma
    Q22 = 2 l2

Eq. 39 prints Q11 = 2 l1 + 2 l2^2 k1 - ... (k1 missing on l1). Q is affine in
sigma, so Q > 0 for every sigma in an interval iff at both ends; the paper
evaluates only sigma = xi+. With k2 = l2 k1 / 2: Q11 = 2 l1 k1 + 4 l2 sigma,
Q12 = -(l1 + l2^2 + 2 sigma) (eq. 40 agrees), and det Q > 0 iff
k1 > ((l1 + l2^2 + 2 sigma)^2 - 8 l2^2 sigma) / (4 l1 l2); eq. 41 prints
"- 2 xi+" inside the square (sign misprint). Q22 > 0 needs l2 > 0, not
"l2 in R" as eq. 27 says.
"""

from __future__ import annotations

import math
from typing import Any

from pathfollow.models import design_model
from pathfollow.params.vehicle import C_CLASS, VehicleParams

DEFAULT_SPEEDS_KMH = (32.5, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0)


def _eig_sym(q11: float, q12: float, q22: float) -> tuple[float, float]:
    mean = 0.5 * (q11 + q22)
    rad = math.hypot(0.5 * (q11 - q22), q12)
    return (mean - rad, mean + rad)


def _matrix_entry(name: str, q11: float, q12: float, q22: float, note: str = "") -> dict[str, Any]:
    lo, hi = _eig_sym(q11, q12, q22)
    out = {"name": name, "matrix": [[q11, q12], [q12, q22]], "eigenvalues": [lo, hi], "positive_definite": bool(lo > 0.0)}
    if note:
        out["note"] = note
    return out


def q_derived(k1: float, k2: float, lambda1: float, lambda2: float, sigma: float) -> tuple[float, float, float]:
    """Q = -(P A(sigma) + A(sigma)^T P) of eqs. 34, 36, 37 (entries q11, q12, q22)."""
    l1, l2 = lambda1, lambda2
    return (2.0 * (l1 + l2 * l2) * k1 - 4.0 * l2 * k2 + 4.0 * l2 * sigma, 2.0 * k2 - l2 * k1 - l1 - l2 * l2 - 2.0 * sigma, 2.0 * l2)


def q_as_printed_39(k1: float, k2: float, lambda1: float, lambda2: float, xi_plus: float) -> tuple[float, float, float]:
    l1, l2 = lambda1, lambda2
    return (2.0 * l1 + 2.0 * l2 * l2 * k1 - 4.0 * l2 * k2 + 4.0 * l2 * xi_plus, 2.0 * k2 - l2 * k1 - l1 - l2 * l2 - 2.0 * xi_plus, 2.0 * l2)


def q_as_printed_40(k1: float, lambda1: float, lambda2: float, xi_plus: float) -> tuple[float, float, float]:
    l1, l2 = lambda1, lambda2
    return (2.0 * l1 * k1 + 4.0 * l2 * xi_plus, -(l1 + l2 * l2 + 2.0 * xi_plus), 2.0 * l2)


def k1_bound_as_printed(lambda1: float, lambda2: float, xi_plus: float) -> float:
    """Right-hand side of eq. 41 as printed."""
    return ((lambda1 + lambda2**2 - 2.0 * xi_plus) ** 2 - 8.0 * lambda2**2 * xi_plus) / (4.0 * lambda1 * lambda2)


def k1_bound_derived(lambda1: float, lambda2: float, sigma: float) -> float:
    """det Q(40) > 0 iff k1 > this (for k2 = lambda2*k1/2, lambda1, lambda2 > 0)."""
    return ((lambda1 + lambda2**2 + 2.0 * sigma) ** 2 - 8.0 * lambda2**2 * sigma) / (4.0 * lambda1 * lambda2)


def levant_condition(k1: float, k2: float, bound: float) -> dict[str, Any]:
    """Levant (1993) sufficient condition, unit control gain: k2 > L, k1^2 >= 4 L (k2+L)/(k2-L)."""
    ok_k2 = k2 > bound
    k1_sq_min = 4.0 * bound * (k2 + bound) / (k2 - bound) if ok_k2 else math.inf
    return {
        "statement": "k2 > L and k1^2 >= 4*L*(k2+L)/(k2-L), L = bound of |d xi/dt|",
        "L": bound,
        "k2_greater_than_L": bool(ok_k2),
        "k1_min": math.sqrt(k1_sq_min) if ok_k2 else None,
        "satisfied": bool(ok_k2 and k1 * k1 >= k1_sq_min),
    }


def moreno_osorio_condition(k1: float, k2: float, bound: float) -> dict[str, Any]:
    """Moreno-Osorio (2012) quadratic Lyapunov function, perturbation in the integral channel.

    P_MO = [[2 k2 + k1^2/2, -k1/2], [-k1/2, 1]] (the paper's P with lambda2 = k1/2,
    lambda1 = 2 k2 + k1^2/4). Q(sigma) = -(P A + A^T P) is positive definite for
    all |sigma| <= L iff k1 > 0 and k2 > L + 2 L^2/k1^2 (worked here: det Q(sigma)
    = k1^2 (k2 - sigma) - 2 sigma^2 up to a factor, worst at sigma = +L).
    """
    lambda2 = 0.5 * k1
    lambda1 = 2.0 * k2 + 0.25 * k1 * k1
    ends = [_matrix_entry(f"sigma={s:+g}", *q_derived(k1, k2, lambda1, lambda2, s)) for s in (-bound, bound)]
    k2_min = bound + 2.0 * bound * bound / (k1 * k1) if k1 > 0 else math.inf
    sat = bool(k1 > 0 and k2 > k2_min)
    return {
        "statement": "k1 > 0 and k2 > L + 2 L^2 / k1^2 (P = [[2k2 + k1^2/2, -k1/2], [-k1/2, 1]])",
        "L": bound,
        "lambda1_equivalent": lambda1,
        "lambda2_equivalent": lambda2,
        "k2_min": k2_min,
        "Q_at_interval_ends": ends,
        "satisfied": sat,
    }


def _finite_time(k1: float, k2: float, lambda1: float, lambda2: float, q: tuple[float, float, float], rho0: tuple[float, float]) -> dict[str, Any]:
    """Eq. 44-45: epsilon = lmin(P)^0.5 lmin(Q) / (2 lmax(P)), t = 2 V(rho0)^0.5 / epsilon."""
    p11, p12, p22 = lambda1 + lambda2**2, -lambda2, 1.0
    p_lo, p_hi = _eig_sym(p11, p12, p22)
    q_lo, _ = _eig_sym(*q)
    v0 = p11 * rho0[0] ** 2 + 2.0 * p12 * rho0[0] * rho0[1] + p22 * rho0[1] ** 2
    if q_lo <= 0.0 or p_lo <= 0.0:
        return {"available": False, "reason": "Q (or P) not positive definite: eq. 44 gives no bound", "V0": v0}
    eps = math.sqrt(p_lo) * q_lo / (2.0 * p_hi)
    return {"available": True, "epsilon": eps, "V0": v0, "t_bound_s": 2.0 * math.sqrt(v0) / eps}


def zero_dynamics(vehicle: VehicleParams, speeds_kmh) -> dict[str, Any]:
    """Eigenvalues of Theta (eq. 12) over speed: s^2 + (mu lr Cr L/(Iz V)) s + mu Cr L/Iz (eq. 13)."""
    c = design_model.coefficients(vehicle)
    omega2 = design_model.zero_dynamics_coefficients(c, 1.0)[1]
    rows = []
    for kmh in speeds_kmh:
        v = kmh / 3.6
        damp = design_model.zero_dynamics_coefficients(c, v)[0]
        disc = damp * damp - 4.0 * omega2
        if disc >= 0.0:
            r = math.sqrt(disc)
            eig = [[-0.5 * (damp + r), 0.0], [-0.5 * (damp - r), 0.0]]
        else:
            r = math.sqrt(-disc)
            eig = [[-0.5 * damp, -0.5 * r], [-0.5 * damp, 0.5 * r]]
        rows.append({"speed_kmh": kmh, "eigenvalues": eig, "damping_ratio": damp / (2.0 * math.sqrt(omega2)), "hurwitz": bool(damp > 0.0 and omega2 > 0.0)})
    critical = design_model.zero_dynamics_coefficients(c, 2.0 * math.sqrt(omega2))[0]  # speed where damping ratio = 1
    return {
        "natural_frequency_rad_s": math.sqrt(omega2),
        "critical_damping_speed_kmh": 3.6 * critical,
        "speeds": rows,
        "all_hurwitz": all(r["hurwitz"] for r in rows),
        "note": (
            "Hurwitz for every V > 0: natural frequency sqrt(mu Cr L/Iz) independent of V, damping ratio "
            f"= {critical:.2f} m/s / V, overdamped below {3.6 * critical:.1f} km/h, underdamped above, -> 0 as V -> inf "
            "(marginal in the limit); one eigenvalue -> 0 as V -> 0 (slow), unstable for V < 0 (reversing)."
        ),
    }


def _condition_41(k1: float, l1: float, l2: float, xi: float) -> dict[str, Any]:
    """Eq. 41 (the k1 bound of eq. 27) as printed and as derived from eq. 40."""
    printed_41 = k1_bound_as_printed(l1, l2, xi)
    derived_41 = k1_bound_derived(l1, l2, xi)
    return {
        "as_printed": {
            "statement": "k1 > ((l1 + l2^2 - 2 xi+)^2 - 8 l2^2 xi+)/(4 l1 l2) > 0",
            "bound": printed_41,
            "k1_exceeds_bound": bool(k1 > printed_41),
            "bound_positive": bool(printed_41 > 0.0),
            "satisfied": bool(k1 > printed_41 > 0.0),
        },
        "derived": {
            "statement": "k1 > ((l1 + l2^2 + 2 sigma)^2 - 8 l2^2 sigma)/(4 l1 l2), sigma = xi+ (and k2 = l2 k1/2, l2 > 0)",
            "bound": derived_41,
            "satisfied": bool(k1 > derived_41 and l2 > 0.0),
            "misprint": "eq. 41 prints '- 2 xi+' inside the square; Q12 of eqs. 39/40 gives '+ 2 xi+'",
        },
    }


def _k2_relation(k1: float, k2: float, l2: float) -> dict[str, Any]:
    """Eq. 27's k2 = lambda2*k1/2, on which eqs. 40-41 rest."""
    k2_rel = 0.5 * l2 * k1
    holds = bool(abs(k2 - k2_rel) <= 1e-9 * max(1.0, abs(k2)))
    note = (f"k2 = 0.5*lambda2*k1 = {k2_rel:g} holds: eqs. 40-41 apply" if holds else
            f"eq. 27 requires k2 = 0.5*lambda2*k1 = {k2_rel:g}; the gains use k2 = {k2:g}, so eqs. 40-41 do not apply to them")
    return {"required_k2": k2_rel, "used_k2": k2, "holds": holds, "note": note}


def gains_report(
    k1: float = 4.5,
    k2: float = 5.0,
    lambda1: float = 1.2,
    lambda2: float = 1.2,
    xi_plus: float = 5.0,
    speeds_kmh=DEFAULT_SPEEDS_KMH,
    vehicle: VehicleParams = C_CLASS,
    s0: float = 1.0,
    sta_rate_gains: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Every gain condition for the STA gains, with verdicts (JSON-serialisable).

    ``xi_plus`` is read as the bound L of |d xi/dt| (the proof's sigma, eq. 33),
    although eq. 27 calls it the bound of xi itself. ``s0`` is the initial
    sliding variable used for the finite-time bound (rho0 = (|s0|^0.5 sign s0, 0)).
    """
    from pathfollow.params.base import in_range

    for name, value in (("k1", k1), ("k2", k2), ("lambda1", lambda1), ("lambda2", lambda2)):  # P and the gains must be > 0
        in_range(1e-6, 1e6)(name, value)
    in_range(0.0, 1e6)("xi_plus", xi_plus)
    in_range(-1e6, 1e6)("s0", s0)
    l1, l2, xi = lambda1, lambda2, xi_plus
    k2_rel = 0.5 * l2 * k1
    rho0 = (math.copysign(math.sqrt(abs(s0)), s0), 0.0)

    q39p = q_as_printed_39(k1, k2, l1, l2, xi)
    q40p = q_as_printed_40(k1, l1, l2, xi)
    q39_sig = {f"{sig:+g}": q_derived(k1, k2, l1, l2, sig) for sig in (-xi, 0.0, xi)}
    q40_sig = {f"{sig:+g}": q_derived(k1, k2_rel, l1, l2, sig) for sig in (-xi, 0.0, xi)}

    def entries(qs, k2v, label):
        out = []
        for key, q in qs.items():
            e = _matrix_entry(f"{label} sigma={key}", *q)
            e["finite_time"] = _finite_time(k1, k2v, l1, l2, q, rho0)
            out.append(e)
        return out

    report: dict[str, Any] = {
        "gains": {"k1": k1, "k2": k2, "lambda1": l1, "lambda2": l2, "xi_plus": xi},
        "condition_27_41": _condition_41(k1, l1, l2, xi),
        "k2_relation": _k2_relation(k1, k2, l2),
        "Q_eq39": {
            "as_printed": _matrix_entry("eq. 39 as printed, sigma = xi+", *q39p, note="Q11 printed as 2 l1 + 2 l2^2 k1 - 4 l2 k2 + 4 l2 xi+"),
            "derived": entries(q39_sig, k2, "derived eq. 39"),
            "misprint": "Q11 should read 2 (l1 + l2^2) k1 - 4 l2 k2 + 4 l2 sigma (k1 missing on l1); Q is affine in sigma so it must be PD at both ends of the sigma interval, not only at +xi+",
        },
        "Q_eq40": {
            "as_printed": _matrix_entry("eq. 40 as printed (k2 = l2 k1/2), sigma = xi+", *q40p),
            "derived": entries(q40_sig, k2_rel, "derived eq. 40"),
            "note": "eq. 40 agrees with the derivation; it assumes k2 = l2 k1/2, not the paper's k2",
        },
        "levant": levant_condition(k1, k2, xi),
        "moreno_osorio": moreno_osorio_condition(k1, k2, xi),
        "bound_mapping": "xi_plus is taken as L, the bound of |d xi/dt| (sigma of eq. 33)",
        "finite_time_initial_condition": {"s0": s0, "rho0": list(rho0)},
        "zero_dynamics": zero_dynamics(vehicle, speeds_kmh),
    }
    report["zero_dynamics_other_speeds"] = zero_dynamics(vehicle, (5.0, 10.0, 20.0, 150.0, 250.0))
    from pathfollow.analysis.sta_rate_gains import sta_rate_report
    from pathfollow.controllers.registry import make_controller

    report["sta_rate"] = sta_rate_report(make_controller("sta-rate", sta_rate_gains).params, vehicle)
    return report


def _fmt_m(entry: dict[str, Any]) -> str:
    (a, b), (_, d) = entry["matrix"]
    lo, hi = entry["eigenvalues"]
    verdict = "PD" if entry["positive_definite"] else "NOT PD"
    return f"[[{a:.4g}, {b:.4g}], [{b:.4g}, {d:.4g}]] eig ({lo:.4g}, {hi:.4g}) {verdict}"


def format_gains_report(report: dict[str, Any]) -> str:
    """Plain-text rendering of :func:`gains_report`."""
    g = report["gains"]
    lines = [
        "Super-twisting gain conditions",
        f"  gains: k1={g['k1']:g} k2={g['k2']:g} lambda1={g['lambda1']:g} lambda2={g['lambda2']:g} xi+={g['xi_plus']:g}",
        f"  ({report['bound_mapping']})",
        "",
    ]
    c = report["condition_27_41"]
    p, d = c["as_printed"], c["derived"]
    lines.append(f"Condition (27)/(41) as printed: k1 > {p['bound']:.4g}: {'yes' if p['k1_exceeds_bound'] else 'no'}; bound > 0: {'yes' if p['bound_positive'] else 'no'} -> {'SATISFIED' if p['satisfied'] else 'NOT satisfied'}")
    lines.append(f"Condition (41) derived:        k1 > {d['bound']:.4g} -> {'SATISFIED' if d['satisfied'] else 'NOT satisfied'}  ({d['misprint']})")
    k = report["k2_relation"]
    lines.append(f"k2 = 0.5*lambda2*k1: {k['note']} -> {'holds' if k['holds'] else 'does NOT hold'}")
    lines.append("")
    for key, title in (("Q_eq39", "Q of eq. 39"), ("Q_eq40", "Q of eq. 40")):
        q = report[key]
        lines.append(f"{title}:")
        lines.append(f"  as printed: {_fmt_m(q['as_printed'])}")
        for e in q["derived"]:
            ft = e["finite_time"]
            tail = f", finite-time bound t <= {ft['t_bound_s']:.3g} s" if ft["available"] else ""
            lines.append(f"  {e['name']}: {_fmt_m(e)}{tail}")
        lines.append(f"  note: {q.get('misprint', q.get('note', ''))}")
    lines.append("")
    lv = report["levant"]
    lines.append(f"Levant: {lv['statement']}: {'SATISFIED' if lv['satisfied'] else 'NOT satisfied'} (k2 > L: {lv['k2_greater_than_L']})")
    mo = report["moreno_osorio"]
    lines.append(f"Moreno-Osorio: {mo['statement']}: k2_min = {mo['k2_min']:.4g} -> {'SATISFIED' if mo['satisfied'] else 'NOT satisfied'}")
    lines.append("")
    zd = report["zero_dynamics"]
    lines.append(f"Zero dynamics (eqs. 11-13): omega_n = {zd['natural_frequency_rad_s']:.3f} rad/s, critical damping at {zd['critical_damping_speed_kmh']:.1f} km/h, all Hurwitz: {zd['all_hurwitz']}")
    for row in sorted(zd["speeds"] + report["zero_dynamics_other_speeds"]["speeds"], key=lambda r: r["speed_kmh"]):
        (a, b), (c2, d2) = row["eigenvalues"]
        lines.append(f"  {row['speed_kmh']:6.1f} km/h: {a:.3f}{b:+.3f}j, {c2:.3f}{d2:+.3f}j  zeta={row['damping_ratio']:.3f}")
    lines.append(f"  {zd['note']}")
    if "sta_rate" in report:
        from pathfollow.analysis.sta_rate_gains import format_sta_rate_report

        lines.append("")
        lines.append(format_sta_rate_report(report["sta_rate"]))
    return "\n".join(lines)
