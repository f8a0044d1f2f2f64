"""The paper's sections of `blocks analyze`'s report.md (sections 2-5) and their terminal
lines, from an analyze() result; registered with the toolkit by :mod:`.sections`."""
from __future__ import annotations

import numpy as np

from blocks.analysis.report import complex_text, number


def error_dynamics_report(result: dict) -> list[str]:
    """Section 2 of report.md: the ideal error dynamics of eq. 5 and the sampled PD loop."""
    e = result["error_dynamics"]
    s = e["sampled_loop"]
    return ["## 2. Ideal error dynamics (eq. 5 / eq. 15)", "",
            f"ε̈ + K_D ε̇ + K_P ε = w with K_P = {e['K_P']:g} 1/s², K_D = {e['K_D']:g} 1/s (block "
            f"`{e['block']}`{', every joint' if e['same_gains'] else ', joint 1; see analysis.json for the others'}), "
            f"and its ZOH discretisation at T = {e['T']:g} s:", "",
            "| | value |", "|---|---|",
            f"| poles s | {', '.join(complex_text(p) for p in e['poles_s'])} |",
            f"| poles z (ZOH) | {', '.join(complex_text(p) for p in e['poles_z'])} |",
            f"| ω_n | {e['wn']:.6g} rad/s |", f"| ζ | {e['zeta']:.6g} |",
            f"| settling time (2 %) | {e['settling_time']:.4g} s (discrete: {e['settling_time_discrete']:.4g} s) |",
            f"| overshoot | {e['overshoot']:.4g} % (discrete: {e['overshoot_discrete']:.4g} %) |",
            f"| rise time | {e['rise_time']:.4g} s |",
            f"| bandwidth (−3 dB) | {e['bandwidth']:.4g} rad/s |",
            f"| DC gain w → ε | {e['dc_gain']:.6g} rad per rad/s² (= 1/K_P) |",
            f"| PD loop phase margin | {e['phase_margin_deg']:.4g}° at {e['crossover']:.4g} rad/s |",
            f"| sampled PD loop phase margin | {s['phase_margin_deg']:.4g}° at {s['crossover']:.4g} rad/s |",
            f"| sampled loop poles z | {', '.join(complex_text(p) for p in s['poles_z'])} |", "",
            _from_points(e),
            "The sampled loop (q̈ = u held, u from the sampled state) is not the ZOH of eq. 5: "
            "its double pole splits and it loses phase margin, by about ω_c·T/2. "
            "Figures: `error_step.png`, `error_bode.png`.", ""]


def _from_points(e: dict) -> str:
    """The sentence on eq. 5 from the law's linearisation at analysis points."""
    p = e.get("from_points")
    if p is None:
        return ""
    pts = ", ".join(f"`{s}`" for s in p["points"][:3])
    return (f"The same equation from the toolkit's analysis points: the law linearised at t = "
            f"{p['t']:g} s from its references ({pts}) to `{p['points'][3]}` gives D̂(q), D̂K_P "
            f"and D̂K_D, so K_P = {', '.join(f'{k:.9g}' for k in p['K_P'])} 1/s² and K_D = "
            f"{', '.join(f'{k:.9g}' for k in p['K_D'])} 1/s (joint coupling "
            f"{p['coupling']:.1g} of the diagonal), whence ω_n = {p['wn'][0]:.6g} rad/s, ζ = "
            f"{p['zeta'][0]:.6g} and a settling time of {p['settling_time'][0]:.4g} s (joint 1). ")


def sampled_loop_report(result: dict) -> list[str]:
    """Section 3: the sampled loop with a perfect model against the ZOH of eq. 5."""
    s = result["sampled_loop"]
    out = ["## 3. The sampled loop with a perfect model", "",
            f"Computed torque on the nominal arm (no payload, no friction), torque held over the "
            f"sample, linearised at t = {s['t']:g} s of the trajectory, against the ZOH error "
            "dynamics of section 2 at the same sample time:", "",
            "| T (s) | max abs(A_loop − A_ZOH) | per second | max abs(λ_loop − λ_ZOH) |", "|---|---|---|---|"]
    for i, T in enumerate(s["T"]):
        out.append(f"| {T:g} | {s['matrix_gap'][i]:.4g} | {s['matrix_gap_per_second'][i]:.4g} | "
                   f"{s['eigenvalue_gap'][i]:.4g} |")
    out += ["", f"Halving T divides the matrix gap by {', '.join(f'{r:.3g}' for r in s['matrix_gap_ratio'])}: "
            "it is O(T²) per step, O(T) per second — the torque hold, not a model error. The "
            f"eigenvalue gap shrinks by {', '.join(f'{r:.3g}' for r in s['eigenvalue_gap_ratio'])} "
            "per halving (a double pole splits like the square root of a perturbation). "
            "Figure: `torque_hold.png`.", ""]
    return out


def arm_loop_report(result: dict) -> list[str]:
    """Section 4: the arm loop without the NN, along the path and against payload."""
    a, p = result["arm_loop"], result["payload"]
    return ["## 4. The arm loop without the NN", "",
            f"The true plant ({a['payload_mass']:g} kg payload, friction) under nominal computed "
            f"torque, linearised at {a['points']} points of one period of the desired trajectory "
            f"(state = (q_d, q̇_d, q̈_d), references = the same). Spectral radius along the path: "
            f"{a['min_spectral_radius']:.6g} … **{a['max_spectral_radius']:.6g}**, against the "
            f"ideal z-pole {a['ideal_pole_z']:.6g}; "
            f"{'stable' if a['stable_along_path'] else 'not stable'} at every point.", "",
            "Friction: 5·sgn(q̇) has derivative 0 wherever q̇ ≠ 0, which is what the central "
            "differences (step 1e-6) see. Where a joint's velocity comes within |q̈|·T of zero it "
            "may reverse inside the sample and the one-step map jumps; those "
            f"{a['points'] - a['smooth_points']} points (t = "
            f"{', '.join(f'{t:g}' for t in a['non_smooth_t']) or 'none'} s) are left out, "
            f"{a['smooth_points']} remain.", "",
            "| payload (kg) | " + " | ".join(f"{m:g}" for m in p["payload_mass"]) + " |",
            "|---|" + "---|" * len(p["payload_mass"]),
            "| max spectral radius | " + " | ".join(f"{r:.5g}" for r in p["spectral_radius"]) + " |", "",
            ("Computed torque alone stops being stable at "
             f"{p['first_unstable_mass']:g} kg." if p["first_unstable_mass"] is not None else
             f"Computed torque alone stays stable up to {p['payload_mass'][-1]:g} kg; the "
             "payload slows the loop (the radius creeps towards 1) but does not destabilise it."),
            "Figures: `arm_loop_path.png`, `payload.png`.", ""]


def eta_limit_report(result: dict) -> list[str]:
    """Section 5: the learning loop's model and its η edges, predicted and measured."""
    return _eta_markdown(result["eta_limit"], result["T"])


def error_dynamics_summary(result: dict) -> list[str]:
    """The terminal line of section 2."""
    e = result["error_dynamics"]
    return [f"  error dynamics (eq. 5): ω_n = {e['wn']:.4g} rad/s, ζ = {e['zeta']:.4g}, "
            f"poles s = {', '.join(complex_text(p) for p in e['poles_s'])}, settling {e['settling_time']:.4g} s"]


def arm_loop_summary(result: dict) -> list[str]:
    """The terminal line of section 4."""
    a, p = result["arm_loop"], result["payload"]
    return [f"  CT loop along the path: max spectral radius {a['max_spectral_radius']:.6g} "
            f"({a['smooth_points']} points); at {p['payload_mass'][-1]:g} kg: "
            f"{p['spectral_radius'][-1]:.6g}"]


def eta_limit_summary(result: dict) -> list[str]:
    """The terminal lines of section 5, one per gradient form."""
    eta = result["eta_limit"]
    return [f"  η edge, {form}: predicted {number(eta[form]['predicted'])}, measured "
            f"{number(eta[form].get('measured'))} (diagram η = {eta['diagram_eta']:g})"
            for form in ("residual", "literal")]


def _eta_markdown(eta: dict, T: float) -> list[str]:
    res, lit = eta["residual"], eta["literal"]
    kp, kd = eta["K_P"][0], eta["K_D"][0]
    rho = eta["rho"]
    out = ["## 5. The learning loop and its η limit", "",
           f"J of eq. 17 factors as J = U·V with U = [K_P⁻¹; K_D⁻¹; I], V = [K_P K_D I] (rank n): "
           f"for K_P = {kp:g}, K_D = {kd:g} the residual output error g = Jℰ moves the network "
           f"along U and the literal g = Jᵀℰ along Vᵀ. What reaches the error equation is "
           f"Ψ = V·φ, so one unit of learning moves Ψ by V·U = {res['loop_gain_V_d']:.6g} (residual) "
           f"or V·Vᵀ = K_P² + K_D² + 1 = {lit['loop_gain_V_d']:.6g} (literal): "
           f"{lit['loop_gain_V_d'] / res['loop_gain_V_d']:.4g} times more.", "",
           "Model (per joint, linear): only the output layer learns, with the hidden activations "
           f"frozen at their magnitude ρ = ‖[h; 1]‖² = {rho['mean']:.4g} (mean over one period with the "
           f"initial weights; {rho['min']:.4g} … {rho['max']:.4g}); eq. 18 momentum α = {eta['alpha']:g}; "
           "the plant is the sampled computed-torque loop with a perfect model and a constant "
           "unmodelled acceleration δ, ε̈ held over the sample and measured by the plant's q̈ at the "
           "end of it. Its state is (ε, ε̇, ε̈_measured, c, Δc) with φ = φ0 + c·d; the "
           "spectral radius of this control.ss against η gives the predicted edge.", "",
           "| gradient form | predicted edge | measured edge | bracket (stable, diverging) | "
           "bisection steps | model radius at the diagram's η |", "|---|---|---|---|---|---|"]
    for form, f in (("residual", res), ("literal", lit)):
        br = f.get("bracket")
        out.append(f"| {form} | {number(f['predicted'])} | {number(f.get('measured'))} | "
                   f"{'–' if br is None else f'{br[0]:.4g}, {br[1]:.4g}'} | "
                   f"{number(f.get('bisection_steps'), 3)} | {f['spectral_radius_at_diagram_eta']:.4g} |")
    eta0 = eta["diagram_eta"]
    out += ["", f"The diagram uses η = {eta0:g} with the {eta['diagram_gradient']} form."]
    if eta0 == 0:
        out += ["", "With η = 0 the network does not learn: its weights keep their initial values "
                "and the loop is computed torque with the untrained network's output added. No "
                "learning edge applies to the diagram as it is. The model's spectral radius at "
                f"η = 0, {res['spectral_radius_at_diagram_eta']:.4g}, is that of weights that no "
                "longer move (eigenvalue 1, with the momentum's α). The edges above are where each "
                "form would diverge once the network learns (η > 0)."]
    measured = [f.get("measured") for f in (res, lit)]
    if all(m is not None and np.isfinite(m) for m in measured) and lit["measured"] < eta0 < res["measured"]:
        out += ["", f"**Why the literal form diverges at the paper's η and the residual does not:** "
                f"at η = {eta['diagram_eta']:g} the literal model's spectral radius is "
                f"{lit['spectral_radius_at_diagram_eta']:.4g} (the error grows that many times per "
                f"sample, so it leaves the limit within a few samples), while the residual model's is "
                f"{res['spectral_radius_at_diagram_eta']:.4g} < 1. The literal form's edge is "
                f"{number(lit['measured'])} measured ({number(lit['predicted'])} predicted), "
                f"{eta['diagram_eta'] / lit['measured']:.3g} times below the paper's η; the residual "
                f"form's edge is {number(res['measured'])} measured ({number(res['predicted'])} predicted), "
                f"{res['measured'] / eta['diagram_eta']:.3g} times above it. The ratio of the two "
                f"predicted edges, {res['predicted'] / lit['predicted']:.4g}, is about the ratio "
                f"of the loop gains V·Vᵀ / V·U. Where the model is optimistic it is because it "
                "leaves out the hidden layer's learning, whose share of Δφ grows with W2 and with "
                "the inputs' magnitude ‖[q_d; q̇_d; q̈_d; 1]‖²."]
    elif eta0 > 0 and any(m is not None for m in measured):
        out += ["", "Against the measured edges: " + "; ".join(
            _against_edge(eta0, form, f) for form, f in (("residual", res), ("literal", lit))) + "."]
    if any(m is not None for m in measured):
        for form, f in (("residual", res), ("literal", lit)):
            if not f.get("monotone", True):
                below = [c for c in f["candidates"] if c["diverged_at"] is not None
                         and c["eta"] < f["bracket"][0]]
                out += ["", f"Not monotone ({form}): η = " + ", ".join(
                    f"{c['eta']:.4g} (diverged at t = {c['diverged_at']:g} s)" for c in below)
                    + " below the edge also diverged: near the edge the outcome is not monotone "
                    "in η (the nonlinear loop is chaotic there), so the edge is the largest stable "
                    "η tried with the smallest diverging one above it."]
        out += ["", "Measured: each candidate is a real run of the diagram through its whole duration "
                "(the second cycle), stable if it never leaves the diagram's limits; candidates run as "
                "batch rows (a diverging row is dropped and the others continue). Every candidate and "
                "its outcome is in analysis.json."]
    out += ["Figure: `eta_limit.png`.", ""]
    return out


def _against_edge(eta0: float, form: str, f: dict) -> str:
    """Where the diagram's η (> 0) lies against one form's measured edge, in words."""
    edge = f.get("measured")
    if edge is None or not np.isfinite(edge):
        return f"the {form} form's edge was not bracketed by the η tried"
    side = "below" if eta0 < edge else "above"
    ratio = edge / eta0 if eta0 < edge else eta0 / edge
    verdict = "stable" if eta0 < edge else "diverges"
    return f"η is {ratio:.3g} times {side} the {form} form's edge {number(edge)} (it {verdict})"



__all__ = ["error_dynamics_report", "sampled_loop_report", "arm_loop_report", "eta_limit_report",
           "error_dynamics_summary", "arm_loop_summary", "eta_limit_summary"]
