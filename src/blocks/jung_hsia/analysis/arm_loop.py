"""The computed-torque arm loop without the NN, linearised along the desired trajectory.

The loop is rebuilt from the diagram's own ComputedTorque and PumaPlant blocks (same
parameters; the plant's payload or friction may be changed) with the references q_r, q̇_r, q̈_r
as Inports, so one Simulator step with many batch rows evaluates the one-step map at many
trajectory points and perturbations at once. States are the plant's (q, q̇, q̈); the q̈ state is
an output of the update only (nothing reads it), so it adds three eigenvalues at 0.

Coulomb friction 5·sgn(q̇) is piecewise constant: its derivative is 0 wherever q̇ ≠ 0, and that
is what central differences with a step of 1e-6 rad/s see. At a tick where a joint's velocity
comes within ``|q̈|``·T of zero, it may change sign inside the sample and the one-step map has a
jump there; such points are flagged ``non_smooth`` and left out of the spectral radius.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from blocks.core.builder import DiagramBuilder
from blocks.core.diagram import Diagram
from blocks.core.errors import DiagramError
from blocks.analysis.export import OneStepMap, block_params, diagram_seed
from blocks.analysis.linearize import central_jacobian, spectrum


@dataclass
class LoopParts:
    """The diagram's computed-torque block, plant block and trajectory source (by name)."""

    ct: str
    plant: str
    trajectory: str | None


def find_loop(diagram: Diagram) -> LoopParts | None:
    """The ComputedTorque block, the PumaPlant it drives and a trajectory source, if present."""
    ct = next((b for b, blk in diagram.blocks.items() if blk.type_label() == "ComputedTorque"), None)
    if ct is None:
        return None
    plant = next((db for (db, dp), (sb, sp) in diagram.driver.items()
                  if (sb, sp) == (ct, "tau") and diagram.blocks[db].type_label() == "PumaPlant"), None)
    if plant is None:
        return None
    traj = next((b for b, blk in diagram.blocks.items()
                 if hasattr(blk, "trajectory") and "q_d" in blk.output_ports), None)
    return LoopParts(ct, plant, traj)


def loop_diagram(diagram: Diagram, parts: LoopParts, *, T: float | None = None,
                 **plant_changes) -> Diagram:
    """The CT + plant loop of ``diagram`` with references as Inports ``ref_q``, ``ref_qd``,
    ``ref_qdd``; ``plant_changes`` override plant parameters (e.g. payload_mass=0 kg). It keeps
    the diagram's seed (:func:`~blocks.analysis.export.diagram_seed`)."""
    from ..arm import ComputedTorque, PumaPlant
    from blocks.library import Inport

    ct_blk, plant_blk = diagram.blocks[parts.ct], diagram.blocks[parts.plant]
    b = DiagramBuilder(diagram.T if T is None else T, name=f"{diagram.name}_ct_loop",
                       seed=diagram_seed(diagram))
    for name in ("ref_q", "ref_qd", "ref_qdd"):
        b.add(name, Inport(width=3))
    b.add("ct", ComputedTorque(**block_params(ct_blk)))
    b.add("plant", PumaPlant(**block_params(plant_blk, q0=[0.0, 0.0, 0.0], qd0=[0.0, 0.0, 0.0],
                                            **plant_changes)))
    for src, dst in (("ref_q.y", "ct.q_r"), ("ref_qd.y", "ct.qd_r"), ("ref_qdd.y", "ct.qdd_r"),
                     ("plant.q", "ct.q"), ("plant.qd", "ct.qd"), ("ct.tau", "plant.tau")):
        b.connect(src, dst)
    b.record("plant.q", "plant.qd", "ct.tau")
    return b.build()


def trajectory_period(diagram: Diagram, name: str) -> float:
    """The period (s) of the trajectory source ``name`` (of its first batch-row group), or the
    diagram's duration for a path that does not repeat."""
    src = diagram.blocks[name]
    period = src.repeats_every(src.trajectories[0][2]) if hasattr(src, "trajectories") else None
    return period or diagram.duration or 1.0


def trajectory_points(diagram: Diagram, parts: LoopParts, n_points: int,
                      span: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Times (s, on the sample grid) and (q_d, q̇_d, q̈_d) stacked as (n_points, 9), spread over
    one period of the trajectory (or ``span`` s)."""
    if parts.trajectory is None:
        raise DiagramError("the computed-torque loop has no trajectory source to linearise along",
                           block=parts.ct)
    src = diagram.blocks[parts.trajectory]
    if span is None:
        span = trajectory_period(diagram, parts.trajectory)
    k = np.unique(np.round(np.linspace(0.0, span, n_points, endpoint=False) / diagram.T)).astype(int)
    t = k * diagram.T
    traj = src.trajectory(t)
    return t, np.concatenate([traj.q, traj.qd, traj.qdd], axis=1)


def loop_jacobians(loop: Diagram, refs: np.ndarray, *, seed: int | None = None) -> np.ndarray:
    """∂x[k+1]/∂x[k] of the loop at the points x = (q_d, q̇_d, q̈_d), references = the same;
    refs (points, 9) -> (points, 9, 9), by batched central differences (only the q, q̇ columns:
    nothing reads the q̈ state)."""
    points = len(refs)
    step = OneStepMap(loop, seed=seed, batch=points * 12)
    return central_jacobian(step, 0, refs, refs, columns=slice(0, 6))


def non_smooth(refs: np.ndarray, T: float) -> np.ndarray:
    """Points where some joint's velocity may cross zero within the sample (friction jump)."""
    qd, qdd = refs[:, 3:6], refs[:, 6:9]
    return np.any(np.abs(qd) <= np.abs(qdd) * T + 1e-6, axis=1)


def along_path(diagram: Diagram, parts: LoopParts, *, n_points: int = 64, seed: int | None = None,
               **plant_changes) -> dict:
    """Eigenvalues of the loop's one-step map at ``n_points`` points of one period."""
    t, refs = trajectory_points(diagram, parts, n_points)
    loop = loop_diagram(diagram, parts, **plant_changes)
    J = loop_jacobians(loop, refs, seed=seed)
    flags = non_smooth(refs, diagram.T)
    eig = [spectrum(A)["eigenvalues"] for A in J]
    radius = np.array([np.max(np.abs(e)) for e in eig])
    smooth = ~flags
    return {"t": t, "eigenvalues": eig, "spectral_radius": radius, "non_smooth": flags,
            "max_spectral_radius": float(radius[smooth].max()) if smooth.any() else float("nan"),
            "jacobians": J}


def payload_sweep(diagram: Diagram, parts: LoopParts, masses, *, n_points: int = 64,
                  seed: int | None = None) -> dict:
    """Largest spectral radius along the path for each payload mass (kg), with the mass where
    computed torque alone stops being stable (first radius ≥ 1), if any."""
    radius = []
    for m in masses:
        radius.append(along_path(diagram, parts, n_points=n_points, seed=seed,
                                 payload_mass=float(m))["max_spectral_radius"])
    radius = np.array(radius)
    unstable = np.nonzero(radius >= 1.0)[0]
    return {"payload_mass": [float(m) for m in masses], "spectral_radius": radius.tolist(),
            "first_unstable_mass": float(masses[unstable[0]]) if unstable.size else None}


def hold_effect(diagram: Diagram, parts: LoopParts, at: float, K_P, K_D,
                factors=(1, 2, 4), seed: int | None = None) -> dict:
    """Section 3: the loop with a perfect model (nominal plant: no payload, no friction) at one
    trajectory point, for T, T/2, T/4, against the ZOH error dynamics of eq. 5 at the same T.

    Reports the eigenvalues of the (q, q̇) block and the gaps max|λ_loop − λ_ZOH| (eigenvalues
    matched by sorting) and ‖A_loop − A_ZOH‖_max, which shrink with T (the torque hold)."""
    import control

    from .error_dynamics import error_system

    src = diagram.blocks[parts.trajectory]
    traj = src.trajectory(np.array([at]))
    refs = np.concatenate([traj.q, traj.qd, traj.qdd], axis=1)
    rows = []
    for f in factors:
        T = diagram.T / f
        loop = loop_diagram(diagram, parts, T=T, payload_mass=0.0, coulomb=0.0, viscous=0.0)
        A = loop_jacobians(loop, refs, seed=seed)[0][:6, :6]
        ideal = np.zeros((6, 6))
        for j, (kp, kd) in enumerate(zip(np.atleast_1d(K_P), np.atleast_1d(K_D))):
            Ad = control.c2d(error_system(kp, kd), T, method="zoh").A
            idx = [j, 3 + j]
            ideal[np.ix_(idx, idx)] = Ad
        lam = np.sort_complex(spectrum(A)["eigenvalues"])
        lam_ideal = np.sort_complex(spectrum(ideal)["eigenvalues"])
        rows.append({"T": T, "eigenvalues": lam, "ideal_eigenvalues": lam_ideal,
                     "eigenvalue_gap": float(np.max(np.abs(lam - lam_ideal))),
                     "matrix_gap": float(np.max(np.abs(A - ideal)))})
    return {"t": float(at), "rows": rows}


__all__ = ["LoopParts", "find_loop", "loop_diagram", "trajectory_points", "loop_jacobians",
           "non_smooth", "along_path", "payload_sweep", "hold_effect"]
