"""What the FMI standard asks of the FMUs, through raw FMI 2 and FMI 3 calls (ctypes)."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from conftest import native_plant_run
from fmu_raw_calls import DISCARD, ERROR, OK, Instance2, Instance3, RawFMU

DT = 0.005


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def raw_plant(request, plant_fmus, tmp_path_factory):
    return RawFMU(plant_fmus[request.param], tmp_path_factory.mktemp(f"raw{request.param}"))


def instance(raw, name="raw", **kw):
    return (Instance2 if raw.version == 2 else Instance3)(raw, name, **kw)


def enter(inst):
    return (inst.setup() == OK and inst.enter() == OK) if inst.fmu.version == 2 else inst.enter() == OK


def test_illegal_sequences_return_error_and_log_why(raw_plant):
    inst = instance(raw_plant)
    assert inst.step(0.0, DT) == ERROR  # before initialisation
    assert any("not allowed in state Instantiated" in m for m in inst.messages(ERROR))
    inst.free()

    inst = instance(raw_plant)
    assert inst.exit() == ERROR  # exit without enter
    assert "not allowed in state Instantiated" in inst.messages(ERROR)[-1]
    inst.free()

    inst = instance(raw_plant)
    assert inst.get("q")[0] == ERROR  # outputs exist only from initialisation on
    inst.free()

    inst = instance(raw_plant)
    inst.initialise()
    assert inst.set("payload_mass", 3.0) == ERROR  # a fixed parameter, in step mode
    assert "cannot be set in state Step Mode" in inst.messages(ERROR)[-1]
    assert inst.step(0.0, DT) == ERROR  # after an Error only reset/free/state restore help
    assert inst.reset() == OK
    inst.initialise()
    assert inst.step(0.0, DT) == OK
    assert inst.terminate() == OK
    assert inst.step(DT, DT) == ERROR  # after terminate
    inst.free()


@pytest.mark.parametrize("h", [0.0, -DT, math.nan, math.inf])
def test_bad_step_size_is_an_error(raw_plant, h):
    inst = instance(raw_plant)
    inst.initialise()
    assert inst.step(0.0, h) == ERROR
    assert "step size" in inst.messages(ERROR)[-1]
    inst.free()


def test_communication_point_must_match_the_fmu_time(raw_plant):
    inst = instance(raw_plant)
    inst.initialise()
    assert inst.step(0.0, DT) == OK
    assert inst.step(3 * DT, DT) == ERROR
    assert "is not the FMU's time" in inst.messages(ERROR)[-1]
    inst.free()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_or_parameter_is_discarded_and_nothing_changes(raw_plant, bad):
    inst = instance(raw_plant)
    assert enter(inst)
    assert inst.set("payload_mass", bad) == DISCARD
    assert inst.set("payload_mass", -1.0) == DISCARD  # below its minimum 0 kg
    assert inst.exit() == OK
    reference = instance(raw_plant, "reference")
    reference.initialise()
    for fmu in (inst, reference):
        assert fmu.set("tau", [10.0, -5.0, 2.0]) == OK
    assert inst.set("tau", [1.0, bad, 3.0]) == DISCARD  # all or nothing
    assert any("rejected" in m for m in inst.messages(DISCARD))
    assert inst.get("tau") == (OK, [10.0, -5.0, 2.0])
    assert inst.step(0.0, DT) == OK and reference.step(0.0, DT) == OK
    assert inst.get("q") == reference.get("q")  # the default payload was kept, tau unchanged
    inst.free()
    reference.free()


def test_an_overflowing_step_is_discarded_at_the_last_good_substep(raw_plant):
    h, substeps = 1.0, 4  # substeps of 0.25 s: k * 0.25 / k is exact, so runs compare bit for bit
    for tau in 10.0 ** np.arange(2, 40, 2):
        inst = instance(raw_plant)
        inst.initialise(substeps=substeps)
        assert inst.set("tau", [tau] * 3) == OK
        status = inst.step(0.0, h)
        if status == DISCARD and inst.last_successful_time()[1] > 0:
            break
        inst.free()
    else:
        raise AssertionError("no torque makes a step fail part way")
    assert "overflowed in RK4 substep" in inst.messages(DISCARD)[-1]
    status, reached = inst.last_successful_time()
    good = round(reached / (h / substeps))
    assert status == OK and 0 < good < substeps and reached == good * h / substeps
    x = inst.get("q")[1] + inst.get("qd")[1] + inst.get("qdd")[1]
    assert np.all(np.isfinite(x))
    # the same substeps taken as a shorter, successful step end in the same state
    shorter = instance(raw_plant, "shorter")
    shorter.initialise(substeps=good)
    shorter.set("tau", [tau] * 3)
    assert shorter.step(0.0, reached) == OK
    assert shorter.get("q")[1] + shorter.get("qd")[1] + shorter.get("qdd")[1] == x
    saved = inst.get_state()
    assert inst.terminate() == OK  # the importer may end the run here
    assert inst.set_state(saved) == OK  # or go back to the last good state and try again
    assert inst.step(reached, h) == ERROR  # but not carry on with the discarded step
    inst.free_state(saved)
    inst.free()
    shorter.free()


def test_fmu_state_get_set_serialize_deserialize(raw_plant):
    taus = np.random.default_rng(1).normal(0, 30, (20, 3))
    a, b = instance(raw_plant, "a"), instance(raw_plant, "b")
    a.initialise(q0=[0.1, 0.2, -0.3])
    b.initialise(payload_mass=0.0)  # another payload: restoring a's state must replace it
    for k in range(10):
        a.set("tau", taus[k]); a.step(k * DT, DT)
    saved = a.get_state()
    data = a.serialize(saved)

    def run_on(inst):
        out = []
        for k in range(10, 20):
            inst.set("tau", taus[k]); assert inst.step(k * DT, DT) == OK
            out.append(inst.get("q")[1] + inst.get("qdd")[1])
        return out

    first = run_on(a)
    assert a.set_state(saved) == OK
    assert run_on(a) == first  # bit for bit
    status, restored = b.deserialize(data)
    assert status == OK
    assert b.set_state(restored) == OK
    assert run_on(b) == first
    assert b.deserialize(data[:-1])[0] == ERROR
    corrupt = bytearray(data); corrupt[0] ^= 0xFF
    c = instance(raw_plant, "c")
    assert c.deserialize(bytes(corrupt))[0] == ERROR
    assert "not a serialised state of this FMU" in c.messages(ERROR)[-1]
    for inst, state in ((a, saved), (b, restored)):
        assert inst.free_state(state) == OK
    for inst in (a, b, c):
        inst.free()


def test_reset_returns_to_the_start_values(raw_plant):
    inst = instance(raw_plant)
    inst.initialise(payload_mass=2.0)
    inst.set("tau", [5.0, 5.0, 5.0]); inst.step(0.0, DT)
    first = inst.get("q")
    assert inst.reset() == OK
    assert enter(inst)
    assert inst.get("payload_mass")[1] == [10.0]
    assert inst.set("payload_mass", 2.0) == OK and inst.set("q0", [0.3, 0.2, 0.1]) == OK
    assert inst.get("q")[1] == [0.3, 0.2, 0.1]  # in initialisation mode: the start it will have
    assert inst.set("q0", [0.0, 0.0, 0.0]) == OK and inst.exit() == OK
    assert inst.get("q")[1] == [0.0, 0.0, 0.0]
    inst.set("tau", [5.0, 5.0, 5.0]); inst.step(0.0, DT)
    assert inst.get("q") == first
    inst.free()


def test_independent_instances_with_different_payloads(raw_plant):
    taus = np.random.default_rng(2).normal(0, 40, (100, 3))
    payloads = (0.0, 10.0, 25.0)
    insts = [instance(raw_plant, f"arm{i}") for i in range(len(payloads))]
    for inst, m in zip(insts, payloads):
        inst.initialise(payload_mass=m, q0=[0.0, -0.5, 0.5])
    q = {i: [] for i in range(len(insts))}
    for k, tau in enumerate(taus):  # interleaved: any shared global would mix them up
        for i, inst in enumerate(insts):
            inst.set("tau", tau)
            assert inst.step(k * DT, DT) == OK
            q[i].append(inst.get("q")[1] + inst.get("qd")[1] + inst.get("qdd")[1])
    finals = []
    for i, m in enumerate(payloads):
        native = native_plant_run(taus, payload_mass=m, q0=[0.0, -0.5, 0.5])[1:]
        np.testing.assert_allclose(np.array(q[i]), native, rtol=0, atol=1e-12 * (1 + np.abs(native).max()))
        finals.append(native[-1])
    assert np.abs(finals[0] - finals[2]).max() > 1e-2  # the payloads do change the motion
    for inst in insts:
        inst.free()


def test_logging_goes_through_the_callback_with_categories(raw_plant):
    inst = instance(raw_plant, logging_on=True)
    assert enter(inst)
    assert any(cat == "logEvents" for _, cat, _ in inst.log)
    assert inst.set("payload_mass", math.nan) == DISCARD
    assert inst.log[-1][:2] == (DISCARD, "logStatusDiscard")
    assert inst.debug_logging(False, ["logStatusDiscard"]) == OK
    n = len(inst.log)
    assert inst.set("payload_mass", math.nan) == DISCARD
    assert len(inst.log) == n  # that category is off now
    assert inst.debug_logging(True, ["logStatusDiscard"]) == OK
    assert inst.set("payload_mass", math.nan) == DISCARD and len(inst.log) == n + 1
    assert inst.debug_logging(True, ["noSuchCategory"]) == ERROR
    assert inst.log[-1][:2] == (ERROR, "logStatusError")
    inst.free()

    quiet = instance(raw_plant, logging_on=False)
    assert enter(quiet)
    assert quiet.set("payload_mass", math.nan) == DISCARD
    assert quiet.log == []  # logging off: only errors are reported
    assert quiet.step(0.0, DT) == ERROR
    assert quiet.log[-1][:2] == (ERROR, "logStatusError")
    quiet.free()


@pytest.mark.parametrize("version", [2, 3])
def test_lti_step_of_more_samples_than_it_can_count_is_an_error(lti_fmus, tmp_path, version):
    """h = 1e300 s is a whole number of samples in floating point, but no count of them fits
    the step loop: Error, not an OK step that left the state as it was."""
    raw = RawFMU(lti_fmus[version], tmp_path)
    inst = instance(raw)
    inst.initialise(x0=[1.0, 0.0])
    assert inst.step(0.0, 1e300) == ERROR
    assert "whole number" in inst.messages(ERROR)[-1]
    inst.free()


def test_calls_for_types_without_variables_are_errors_even_with_null_references(raw_plant):
    """Boolean/String (FMI 3 also Int8.., Binary) calls: Error naming the reference; NULL
    references with nvr > 0 are an Error too, never a read through NULL."""
    from ctypes import c_size_t, c_uint, c_void_p

    for function in ("GetBoolean", "SetString") + (("GetUInt8", "SetBinary") if raw_plant.version == 3 else ()):
        inst = instance(raw_plant)
        assert enter(inst)
        call = getattr(inst.lib, f"fmi{raw_plant.version}{function}")
        refs, values = (c_uint * 1)(7), (ctypes.c_double * 4)()
        extra = (() if raw_plant.version == 2 else (c_size_t(1),))
        if function == "SetBinary":  # (..., valueSizes, values, nValues)
            extra = (c_void_p(ctypes.addressof(values)), c_size_t(1))
        assert call(c_void_p(inst.c), refs, c_size_t(1), values, *extra) == ERROR, function
        assert "value reference 7" in inst.messages(ERROR)[-1]
        inst.free()
        inst = instance(raw_plant)
        assert enter(inst)
        assert call(c_void_p(inst.c), None, c_size_t(1), values, *extra) == ERROR, function
        assert "NULL" in inst.messages(ERROR)[-1]
        inst.free()
