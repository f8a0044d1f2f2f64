"""Raw FMI calls through ctypes (no fmpy wrapper in between): load an FMU's binary and call
its C functions directly, collecting every log message."""
from __future__ import annotations

import ctypes
import zipfile
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
    fmi2CallbackFreeMemoryTYPE
from fmpy.fmi3 import fmi3LogMessageCallback, fmi3IntermediateUpdateCallback

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
_libc = ctypes.CDLL(None)
_libc.calloc.restype = c_void_p
_libc.calloc.argtypes = [c_size_t, c_size_t]
_libc.free.argtypes = [c_void_p]


class RawFMU:
    """One extracted FMU: its model description, value references by name, and its library."""

    def __init__(self, fmu: Path, folder: Path):
        folder.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
        self.md = read_model_description(str(fmu))
        self.version = int(self.md.fmiVersion[0])
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        ident = self.md.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(next((folder / "binaries").glob(f"*/{ident}.*"))))
        self.token = self.md.guid.encode()

    def refs(self, *names):
        """Value references: FMI 2 scalar names ('tau[1]'), FMI 3 variable names ('tau')."""
        return (c_uint * len(names))(*[self.vr[n] for n in names])


class _Calls:
    """The calls FMI 2 and FMI 3 share but for the name (``self.names``: role -> C function)."""

    def _call(self, role, *args):
        return getattr(self.lib, self.names[role])(c_void_p(self.c), *args)

    def messages(self, status=None):
        return [m for s, _, m in self.log if status is None or s == status]

    def get_state(self):
        state = c_void_p()
        assert self._call("get_state", byref(state)) == OK
        return state

    def set_state(self, state):
        return self._call("set_state", state)

    def free_state(self, state):
        return self._call("free_state", byref(state))

    def serialize(self, state) -> bytes:
        size = c_size_t()
        assert self._call("state_size", state, byref(size)) == OK
        buf = (ctypes.c_char * size.value)()
        assert self._call("serialize", state, buf, size) == OK
        return bytes(buf)

    def deserialize(self, data: bytes):
        state = c_void_p()
        buf = (ctypes.c_char * len(data)).from_buffer_copy(data)
        return self._call("deserialize", buf, c_size_t(len(data)), byref(state)), state

    def debug_logging(self, on, categories=()):
        arr = (c_char_p * max(len(categories), 1))(*[c.encode() for c in categories])
        return self._call("debug_logging", int(on), len(categories), arr)

    def reset(self):
        return self._call("reset")

    def terminate(self):
        return self._call("terminate")

    def free(self):
        if self.c:
            getattr(self.lib, self.names["free"])(c_void_p(self.c))
            self.c = None


def _names(prefix: str, state: str) -> dict[str, str]:
    return {"get_state": f"{prefix}Get{state}", "set_state": f"{prefix}Set{state}",
            "free_state": f"{prefix}Free{state}", "state_size": f"{prefix}Serialized{state}Size",
            "serialize": f"{prefix}Serialize{state}",
            "deserialize": f"{prefix}{'DeSerialize' if prefix == 'fmi2' else 'Deserialize'}{state}",
            "debug_logging": f"{prefix}SetDebugLogging", "reset": f"{prefix}Reset",
            "terminate": f"{prefix}Terminate", "free": f"{prefix}FreeInstance"}


class Instance2(_Calls):
    """An FMI 2 co-simulation instance called through its raw C API."""

    names = _names("fmi2", "FMUstate")

    def __init__(self, fmu: RawFMU, name: str = "raw", logging_on: bool = True):
        self.fmu, self.lib, self.log = fmu, fmu.lib, []
        self._logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = self._logger
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: _libc.calloc(n, s))
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: _libc.free(p))
        self._cb.componentEnvironment = None
        lib = self.lib
        lib.fmi2Instantiate.restype = c_void_p
        lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
        self.c = lib.fmi2Instantiate(name.encode(), 1, fmu.token, b"file:///tmp", ctypes.addressof(self._cb),
                                     0, int(logging_on))
        assert self.c, "fmi2Instantiate returned NULL"
        for fn in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                   "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger",
                   "fmi2Terminate", "fmi2Reset", "fmi2GetRealStatus", "fmi2GetStatus", "fmi2SetDebugLogging",
                   "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize",
                   "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate"):
            getattr(lib, fn).restype = c_int
        lib.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        lib.fmi2FreeInstance.argtypes = [c_void_p]

    def _on_log(self, env, name, status, category, message):
        self.log.append((status, category.decode(), message.decode()))

    def setup(self, start=0.0):
        return self.lib.fmi2SetupExperiment(c_void_p(self.c), 0, 0.0, start, 0, 0.0)

    def enter(self):
        return self.lib.fmi2EnterInitializationMode(c_void_p(self.c))

    def exit(self):
        return self.lib.fmi2ExitInitializationMode(c_void_p(self.c))

    def initialise(self, **params):
        assert self.setup() == OK and self.enter() == OK
        for name, values in params.items():
            assert self.set(name, values) == OK, self.log
        assert self.exit() == OK, self.log

    def _scalars(self, name, n=None):
        if name in self.fmu.vr:
            return [name]
        n = n or sum(1 for v in self.fmu.vr if v.startswith(name + "["))
        return [f"{name}[{i}]" for i in range(1, n + 1)]

    def set(self, name, values):
        values = [values] if isinstance(values, (int, float)) else list(values)
        names = self._scalars(name, len(values))
        typ = next(v for v in self.fmu.md.modelVariables if v.name == names[0]).type
        if typ == "Integer":
            return self.lib.fmi2SetInteger(c_void_p(self.c), self.fmu.refs(*names), len(names),
                                           (c_int * len(values))(*values))
        return self.lib.fmi2SetReal(c_void_p(self.c), self.fmu.refs(*names), len(names),
                                    (c_double * len(values))(*values))

    def get(self, name):
        names = self._scalars(name)
        out = (c_double * len(names))()
        status = self.lib.fmi2GetReal(c_void_p(self.c), self.fmu.refs(*names), len(names), out)
        return status, list(out)

    def step(self, t, h):
        return self.lib.fmi2DoStep(c_void_p(self.c), c_double(t), c_double(h), 1)

    def last_successful_time(self):
        value = c_double()
        status = self.lib.fmi2GetRealStatus(c_void_p(self.c), 2, byref(value))
        return status, value.value


class Instance3(_Calls):
    """An FMI 3 co-simulation instance called through its raw C API (array variables)."""

    names = _names("fmi3", "FMUState")

    def __init__(self, fmu: RawFMU, name: str = "raw", logging_on: bool = True):
        self.fmu, self.lib, self.log = fmu, fmu.lib, []
        self._logger = fmi3LogMessageCallback(self._on_log)
        lib = self.lib
        lib.fmi3InstantiateCoSimulation.restype = c_void_p
        lib.fmi3InstantiateCoSimulation.argtypes = [c_char_p, c_char_p, c_char_p, c_int, c_int, c_int, c_int,
                                                    c_void_p, c_size_t, c_void_p, fmi3LogMessageCallback,
                                                    fmi3IntermediateUpdateCallback]
        self.c = lib.fmi3InstantiateCoSimulation(name.encode(), fmu.token, b"/tmp/", 0, int(logging_on), 0, 0,
                                                 None, 0, None, self._logger, fmi3IntermediateUpdateCallback())
        assert self.c, "fmi3InstantiateCoSimulation returned NULL"
        for fn in ("fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3DoStep", "fmi3GetFloat64",
                   "fmi3SetFloat64", "fmi3GetInt32", "fmi3SetInt32", "fmi3Terminate", "fmi3Reset",
                   "fmi3SetDebugLogging", "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState",
                   "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState"):
            getattr(lib, fn).restype = c_int
        lib.fmi3EnterInitializationMode.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        lib.fmi3DoStep.argtypes = [c_void_p, c_double, c_double, c_int, POINTER(ctypes.c_bool),
                                   POINTER(ctypes.c_bool), POINTER(ctypes.c_bool), POINTER(c_double)]
        lib.fmi3FreeInstance.argtypes = [c_void_p]
        self.sizes = {v.name: (int(v.dimensions[0].start) if v.dimensions else 1) for v in fmu.md.modelVariables}
        self.types = {v.name: v.type for v in fmu.md.modelVariables}
        self.last_time = None

    def _on_log(self, env, status, category, message):
        self.log.append((status, category.decode(), message.decode()))

    def enter(self, start=0.0):
        return self.lib.fmi3EnterInitializationMode(c_void_p(self.c), 0, 0.0, start, 0, 0.0)

    def exit(self):
        return self.lib.fmi3ExitInitializationMode(c_void_p(self.c))

    def initialise(self, **params):
        assert self.enter() == OK
        for name, values in params.items():
            assert self.set(name, values) == OK, self.log
        assert self.exit() == OK, self.log

    def set(self, name, values):
        values = [values] if isinstance(values, (int, float)) else list(values)
        if self.types[name] == "Int32":
            return self.lib.fmi3SetInt32(c_void_p(self.c), self.fmu.refs(name), 1,
                                         (ctypes.c_int32 * len(values))(*values), len(values))
        return self.lib.fmi3SetFloat64(c_void_p(self.c), self.fmu.refs(name), 1,
                                       (c_double * len(values))(*values), len(values))

    def get(self, name):
        n = self.sizes[name]
        out = (c_double * n)()
        status = self.lib.fmi3GetFloat64(c_void_p(self.c), self.fmu.refs(name), 1, out, n)
        return status, list(out)

    def step(self, t, h):
        flags = [ctypes.c_bool() for _ in range(3)]
        last = c_double()
        status = self.lib.fmi3DoStep(c_void_p(self.c), c_double(t), c_double(h), 1,
                                     *[byref(f) for f in flags], byref(last))
        self.last_time = last.value
        return status

    def last_successful_time(self):
        return OK, self.last_time
