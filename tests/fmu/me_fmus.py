"""The model-exchange test models (C in me_models/, ours) as FMUModels, built by the tests with
blocks' own exporter: never committed binaries."""
from __future__ import annotations

from pathlib import Path

from blocks.fmu import FMUModel, build_fmu
from blocks.fmu.variables import Exchange, Variable

SOURCES = Path(__file__).parent / "me_models"

BALL_H0, BALL_G, BALL_E = 1.0, 9.81, 0.7  # m, m/s², restitution
DAHLQUIST_K, DAHLQUIST_X0, DAHLQUIST_T_KICK, DAHLQUIST_KICK = -0.8, 1.0, 0.55, 0.5  # 1/s, 1, s, 1
VDP_MU, VDP_X0 = 1.0, (2.0, 0.0)
RESET_LIMIT = 0.25
OSCILLATOR_W = 2.0  # 1/s


def _model(identifier, description, variables, source, exchange, co_simulation=False):
    return FMUModel(identifier=identifier, description=description, variables=tuple(variables),
                    sources={"model.c": (SOURCES / source).read_text()}, step_size=0.01,
                    stop_time=2.0, exchange=exchange, co_simulation=co_simulation)


def bouncing_ball() -> FMUModel:
    """h (m) and v (m/s) from h0 = 1 m, g = 9.81 m/s², e = 0.7; event indicator z = h."""
    return _model("BouncingBall", "a bouncing ball (model exchange)", [
        Variable("h", "output", unit="m", start=(BALL_H0,), description="height"),
        Variable("der(h)", "local", unit="m/s", description="dh/dt"),
        Variable("v", "output", unit="m/s", start=(0.0,), description="velocity"),
        Variable("der(v)", "local", unit="m/s2", description="dv/dt"),
        Variable("g", "parameter", unit="m/s2", start=(BALL_G,), description="gravity"),
        Variable("e", "parameter", unit="1", start=(BALL_E,), description="restitution"),
        Variable("z", "local", unit="m", description="event indicator: the height"),
    ], "bouncing_ball.c", Exchange(states=(("h", "der(h)"), ("v", "der(v)")), event_indicators=("z",)))


def dahlquist() -> FMUModel:
    """x' = k x from x0, kicked by ``kick`` at the time event t_kick, ending the simulation at
    the time event t_stop (model exchange); both interfaces."""
    return _model("Dahlquist", "x' = k x with a kick at t_kick (both interfaces)", [
        Variable("x", "output", unit="1", start=(DAHLQUIST_X0,), description="the state"),
        Variable("der(x)", "local", unit="1/s", description="dx/dt"),
        Variable("k", "parameter", unit="1/s", start=(DAHLQUIST_K,), description="rate"),
        Variable("t_kick", "parameter", unit="s", start=(DAHLQUIST_T_KICK,), description="time of the kick"),
        Variable("kick", "parameter", unit="1", start=(DAHLQUIST_KICK,), description="jump of x at t_kick"),
        Variable("t_stop", "parameter", unit="s", start=(1e9,), description="model exchange: the end"),
    ], "dahlquist.c", Exchange(states=(("x", "der(x)"),)), co_simulation=True)


def van_der_pol() -> FMUModel:
    return _model("VanDerPol", "Van der Pol's oscillator (model exchange)", [
        Variable("x0", "output", unit="1", start=(VDP_X0[0],), description="position"),
        Variable("der(x0)", "local", unit="1/s", description="dx0/dt"),
        Variable("x1", "output", unit="1", start=(VDP_X0[1],), description="velocity"),
        Variable("der(x1)", "local", unit="1/s", description="dx1/dt"),
        Variable("mu", "parameter", unit="1", start=(VDP_MU,), description="damping"),
    ], "van_der_pol.c", Exchange(states=(("x0", "der(x0)"), ("x1", "der(x1)"))))


def reset_integrator() -> FMUModel:
    """x' = u, reset to 0 by a step event after a step that leaves x > limit."""
    return _model("ResetIntegrator", "x' = u, reset to 0 at the step that leaves it above limit", [
        Variable("u", "input", unit="1", start=(0.0,), description="rate"),
        Variable("x", "output", unit="1", start=(0.0,), description="the integral"),
        Variable("der(x)", "local", unit="1/s", description="dx/dt"),
        Variable("resets", "output", unit="1", description="resets so far"),
        Variable("limit", "parameter", unit="1", start=(RESET_LIMIT,), description="reset above this"),
    ], "reset_integrator.c", Exchange(states=(("x", "der(x)"),)))


def oscillator() -> FMUModel:
    """x'' = -w² x as one array state x = (position, velocity) from (1, 0): FMI 3 arrays, FMI 2
    structured names x[1], x[2], der(x[1]), der(x[2])."""
    return _model("Oscillator", "the harmonic oscillator, one array state (model exchange)", [
        Variable("x", "output", size=2, unit="1", start=(1.0, 0.0), description="position, velocity"),
        Variable("der(x)", "local", size=2, unit="1/s", description="dx/dt"),
        Variable("w", "parameter", unit="1/s", start=(OSCILLATOR_W,), description="angular frequency"),
    ], "oscillator.c", Exchange(states=(("x", "der(x)"),)))


MODELS = {"ball": bouncing_ball, "dahlquist": dahlquist, "vdp": van_der_pol, "reset": reset_integrator,
          "osc": oscillator}


def build_me_fmus(folder: Path) -> dict[tuple[str, int], Path]:
    """(model, FMI version) -> the built FMU, for every model and both versions."""
    return {(name, v): build_fmu(make(), folder / f"{name}-me-fmi{v}.fmu", v)
            for name, make in MODELS.items() for v in (2, 3)}
