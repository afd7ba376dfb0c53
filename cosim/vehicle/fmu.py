"""Open and step a vehicle FMU (any FMI 2.0 or 3.0 Co-Simulation FMU) through fmpy.

The FMU is checked (file, archive, Co-Simulation, binary for this machine,
variables through the scenario's map) before anything runs, extracted once and
instantiated once. As in fmpy (FMU2Slave / FMU3Slave), one class per FMI version:
`VehicleFMU` holds what both share (loading, variable lookup, the pre-allocated
ctypes arrays, errors, reset and close), `Fmi2VehicleFMU` and `Fmi3VehicleFMU`
hold the version's calls, and `open_fmu` picks the class from the
modelDescription. The hot path (`VehicleFMU.step`) calls the FMI functions
through ctypes prototypes bound once, with pre-allocated value-reference and
value arrays: set inputs, doStep, get outputs, about 10 us a tick.
"""

from __future__ import annotations

import ctypes
import logging
import os
import shutil
import tempfile
import zipfile
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Mapping
from ctypes import POINTER, byref, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
from functools import partial
from pathlib import Path

from cosim.vehicle.errors import FmuCallError, FmuFileError, VehicleFmuError
from cosim.vehicle.interface import OUTPUTS, PARAMETERS, ResolvedInterface, point_ahead, resolve_interface
from cosim.world.state import VehicleState

log = logging.getLogger(__name__)

_STATUS_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
#: default input values set before initialisation (still, dry road)
DEFAULT_INPUTS = (0.0, 0.0, 0.7)


def _library_suffix() -> str:
    import fmpy

    return fmpy.sharedLibraryExtension


def _inspect(path: str | Path) -> tuple[object, type[VehicleFMU]]:
    """The checks of `inspect_fmu`; its ModelDescription and the adapter class for its FMI version."""
    from fmpy import read_model_description

    p = Path(path)
    if not p.exists():
        raise FmuFileError(f"vehicle FMU {p}: no such file; build the built-in one with `cosim build-fmu`, "
                           "or fix [vehicle] fmu in the scenario")
    if p.is_dir() or not zipfile.is_zipfile(p):
        raise FmuFileError(f"vehicle FMU {p}: not an FMU (an FMU is a zip archive with a modelDescription.xml)")
    with zipfile.ZipFile(p) as zf:
        names = zf.namelist()
    if "modelDescription.xml" not in names:
        raise FmuFileError(f"vehicle FMU {p}: not an FMU: the archive has no modelDescription.xml")
    try:
        md = read_model_description(str(p), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions / lxml errors for broken XML
        raise FmuFileError(f"vehicle FMU {p}: invalid modelDescription.xml: {e}") from None
    cls = fmu_class(md, where=f"vehicle FMU {p}")
    if md.coSimulation is None:
        kind = "Model Exchange only" if md.modelExchange is not None else "neither Co-Simulation nor Model Exchange"
        raise FmuFileError(f"vehicle FMU {p}: {kind}; we need an FMI Co-Simulation FMU: "
                           "export it with Co-Simulation enabled in the tool that made it")
    folder = cls.binary_folder()
    binary = f"binaries/{folder}/{md.coSimulation.modelIdentifier}{_library_suffix()}"
    if binary not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        raise FmuFileError(
            f"vehicle FMU {p}: no binary for this platform ({folder}): expected {binary}, the FMU has "
            f"{', '.join(have) if have else 'no binaries'}; export or compile it for {folder}")
    return md, cls


def inspect_fmu(path: str | Path):
    """Check that `path` is a Co-Simulation FMU with a binary for this machine; its fmpy ModelDescription."""
    return _inspect(path)[0]


def fmu_class(model_description, where: str = "vehicle FMU") -> type[VehicleFMU]:
    """The adapter class for a modelDescription's FMI version (2.x or 3.x)."""
    version = str(model_description.fmiVersion)
    for cls in (Fmi2VehicleFMU, Fmi3VehicleFMU):
        if version.startswith(f"{cls.fmi_version}."):
            return cls
    raise FmuFileError(f"{where}: FMI {version} is not supported; export it as FMI 2.0 or 3.0")


def open_fmu(path: str | Path, *, variables: Mapping[str, str] | None = None,
             parameters: Mapping[str, float] | None = None, fmu_parameters: Mapping[str, float] | None = None,
             instance_name: str = "ego", logging_on: bool = False, log_size: int = 200,
             pose_offset_m: float = 0.0) -> VehicleFMU:
    """Check, load, instantiate and initialise the FMU at `path` with the class for its FMI version.

    ``parameters`` are by our names (DESIGN: x0, y0, theta0, energy0, L, mass, ...),
    ``fmu_parameters`` by the FMU's own names; ``variables`` maps our names to the FMU's.
    ``pose_offset_m``: the FMU's x, y are this far ahead of the rear axle (0: the rear axle, ours);
    the adapter's x0, y0 and states are the rear axle's all the same.
    """
    md, cls = _inspect(path)
    return cls(path, md, variables=variables, parameters=parameters, fmu_parameters=fmu_parameters,
               instance_name=instance_name, logging_on=logging_on, log_size=log_size,
               pose_offset_m=pose_offset_m)


def _format_log(status, category, message) -> str:
    cat = category.decode("utf-8", "replace") if isinstance(category, bytes) else str(category or "")
    msg = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message or "")
    return f"[{_STATUS_NAMES.get(int(status), status)}] {cat}: {msg}"


class VehicleFMU(ABC):
    """One vehicle FMU instance, stepped in lock step by the master; made by `open_fmu`.

    What both FMI versions share; a subclass per version supplies the fmpy slave, the
    instantiation, the initialisation calls and the ctypes prototypes of the hot path.
    """

    #: FMI major version of the subclass
    fmi_version: int
    #: the FMI function that sets the inputs (named in its error)
    set_inputs_call: str
    #: bound by `_bind_calls` over the pre-allocated arrays: set the inputs, get the outputs; the FMI status
    _set_inputs: Callable[[], int]
    _get_outputs: Callable[[], int]

    def __init__(self, path: str | Path, model_description, *, variables: Mapping[str, str] | None = None,
                 parameters: Mapping[str, float] | None = None,
                 fmu_parameters: Mapping[str, float] | None = None,
                 instance_name: str = "ego", logging_on: bool = False, log_size: int = 200,
                 pose_offset_m: float = 0.0) -> None:
        from fmpy import extract

        self.path = Path(path)
        self._closed = True
        self._unzip_dir: str | None = None
        self._fmu = None
        where = f"vehicle FMU {self.path}"
        md = model_description
        self.model_description = md
        self.interface: ResolvedInterface = resolve_interface(md, variables, fmu_parameters, where=where)
        parameters = dict(parameters or {})
        unknown = sorted(set(parameters) - {p.name for p in PARAMETERS})
        if unknown:
            raise VehicleFmuError(f"{where}: unknown parameter name(s) {unknown}; ours are "
                                  f"{', '.join(p.name for p in PARAMETERS)}")
        self._parameters = parameters
        self._fmu_parameters = dict(fmu_parameters or {})
        #: the FMU's pose point, this far ahead of the rear axle (see open_fmu)
        self.pose_offset_m = float(pose_offset_m)
        self.instance_name = instance_name
        self.logging_on = logging_on
        self.messages: deque[str] = deque(maxlen=log_size)

        self._unzip_dir = tempfile.mkdtemp(prefix="cosim-fmu-")
        try:
            extract(str(self.path), unzipdir=self._unzip_dir)
            self._load(md)
            self._closed = False
            self._instantiate()
            if not self._fmu.component:
                raise self._error("instantiate", None)
            self._bind_hot_path()
            self._initialize(self._parameter_pairs())
        except BaseException:
            self._closed = False
            self.close()
            raise

    # ------------------------------------------------------------------ the version's calls
    @staticmethod
    @abstractmethod
    def binary_folder() -> str:
        """The folder under binaries/ that holds this machine's binary."""

    @abstractmethod
    def _new_slave(self, md):
        """The fmpy slave object (loads the binary)."""

    @abstractmethod
    def _instantiate(self) -> None:
        """Instantiate the Co-Simulation instance, with its log going to ``self.messages``."""

    @abstractmethod
    def _enter_initialization(self, vrs: list[int], values: list[float]) -> None:
        """Set the start values and go through initialisation mode at time 0."""

    @abstractmethod
    def _bind_calls(self, dll) -> None:
        """``self._set_inputs()`` and ``self._get_outputs()`` (status, no arguments: they read and write
        the pre-allocated arrays) and the doStep prototype ``_do_step`` uses."""

    @abstractmethod
    def _do_step(self, time_s: float, dt: float) -> int:
        """doStep from ``time_s`` by ``dt``; the FMI status."""

    # ------------------------------------------------------------------ setup
    def _load(self, md) -> None:
        cwd = os.getcwd()  # fmpy changes into the binary's folder to load it and stays there if that fails
        try:
            self._fmu = self._new_slave(md)
        except Exception as e:
            raise FmuFileError(f"vehicle FMU {self.path}: cannot load its binary ({e}); "
                               "it may be built for another platform or miss FMI functions") from None
        finally:
            os.chdir(cwd)

    def _at_fmu_point(self, parameters: Mapping[str, float]) -> dict[str, float]:
        """``parameters`` with the start pose (rear axle) x0, y0 moved to the FMU's pose point."""
        out = dict(parameters)
        if self.pose_offset_m and "x0" in out and "y0" in out:
            theta0 = out.get("theta0", self._parameters.get("theta0", 0.0))
            out["x0"], out["y0"] = point_ahead(out["x0"], out["y0"], theta0, self.pose_offset_m)
        return out

    def _parameter_pairs(self) -> list[tuple[int, float]]:
        pairs = {}
        for name, value in self._at_fmu_point(self._parameters).items():
            vr = self.interface.parameter_vrs.get(name)
            if vr is not None:
                pairs[vr] = float(value)
        for name, value in self._fmu_parameters.items():
            pairs[self.interface.extra_parameter_vrs[name]] = float(value)  # explicit FMU names win
        return sorted(pairs.items())

    def _initialize(self, pairs: list[tuple[int, float]]) -> None:
        vrs = [vr for vr, _ in pairs] + list(self.interface.input_vrs)
        values = [v for _, v in pairs] + list(DEFAULT_INPUTS)
        self._enter_initialization(vrs, values)
        self._fmu_time = 0.0
        self._read_outputs()

    def _bind_hot_path(self) -> None:
        """The arrays the hot path reads and writes, then the version's ctypes prototypes over them."""
        self._c = c_void_p(self._fmu.component)
        self._in_vrs = (c_uint * 3)(*self.interface.input_vrs)
        self._in_values = (c_double * 3)(*DEFAULT_INPUTS)
        present = [(i, vr) for i, vr in enumerate(self.interface.output_vrs) if vr is not None]
        self._out_positions = tuple(i for i, _ in present)
        self._all_outputs = len(present) == len(OUTPUTS)
        self._n_out = len(present)
        self._out_vrs = (c_uint * self._n_out)(*[vr for _, vr in present])
        self._out_values = (c_double * self._n_out)()
        self._bind_calls(self._fmu.dll)

    # ------------------------------------------------------------------ errors
    def _error(self, what: str, status: int | None, detail: str = "") -> FmuCallError:
        self._failed = True  # after an error FMI allows only reset and free: close() skips terminate
        st = f" failed ({detail})" if detail else "" if status is None else f" returned {_STATUS_NAMES.get(status, status)}"
        tail = list(self.messages)[-20:]
        logs = ("; the FMU logged:\n    " + "\n    ".join(tail)) if tail else "; the FMU logged nothing"
        return FmuCallError(f"vehicle FMU {self.path}: {what}{st} at t={getattr(self, '_fmu_time', 0.0):.6g} s"
                            + logs)

    def _call(self, what: str, fn):
        from fmpy.fmi1 import FMICallException

        try:
            return fn()
        except FMICallException as e:
            raise self._error(what, getattr(e, "status", None)) from None
        except VehicleFmuError:
            raise
        except Exception as e:
            raise self._error(what, None, str(e)) from None

    # ------------------------------------------------------------------ stepping
    def _read_outputs(self) -> VehicleState:
        st = self._get_outputs()
        if st > 1:
            raise self._error("getting the outputs", st)
        o = self._out_values
        if self._all_outputs:
            state = VehicleState(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7])
        else:
            full = [0.0] * len(OUTPUTS)
            for k, pos in enumerate(self._out_positions):
                full[pos] = o[k]
            state = VehicleState(*full)
        if self.pose_offset_m:   # the FMU's pose point -> our rear axle
            state.x, state.y = point_ahead(state.x, state.y, state.theta, -self.pose_offset_m)
        self._state = state
        return state

    def step(self, v_cmd: float, steer_rate_cmd: float, mu: float, dt: float) -> VehicleState:
        """Set the inputs, advance the FMU by dt seconds, return the new true state."""
        if self._closed:
            raise VehicleFmuError(f"vehicle FMU {self.path}: step() after close()")
        values = self._in_values
        values[0] = v_cmd
        values[1] = steer_rate_cmd
        values[2] = mu
        st = self._set_inputs()
        if st > 1:
            raise self._error(f"setting the inputs ({self.set_inputs_call})", st)
        st = self._do_step(self._fmu_time, dt)
        if st:
            if st > 1:
                raise self._error(f"doStep(dt={dt:g} s)", st)
            log.warning("vehicle FMU %s: doStep at t=%.6g s returned Warning: %s", self.path, self._fmu_time,
                        self.messages[-1] if self.messages else "(no message)")
        self._fmu_time += dt
        self.time_s += dt
        return self._read_outputs()

    @property
    def state(self) -> VehicleState:
        """The FMU's current outputs."""
        return self._state

    # ------------------------------------------------------------------ reset / relocate
    def _reset(self, overrides: Mapping[str, float]) -> None:
        if self._closed:
            raise VehicleFmuError(f"vehicle FMU {self.path}: reset() after close()")
        fmu = self._fmu
        self._call("reset", fmu.reset)
        self._failed = False
        pairs = dict(self._parameter_pairs())
        for name, value in self._at_fmu_point(overrides).items():
            vr = self.interface.parameter_vrs.get(name)
            if vr is not None:
                pairs[vr] = float(value)
        self._initialize(sorted(pairs.items()))

    def reset(self) -> VehicleState:
        """Back to the initial state (time 0, the parameters it was opened with)."""
        self._reset({})
        self.time_s = 0.0
        return self._state

    def relocate(self, x: float, y: float, theta: float) -> VehicleState:
        """Move the car to a new pose at rest, keeping the battery's energy and the run clock (kidnap).
        Re-initialises the FMU from its parameters x0, y0, theta0, energy0."""
        energy = self._state.energy_J
        self._reset({"x0": x, "y0": y, "theta0": theta, "energy0": energy})
        return self._state

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Terminate and free the instance, unload the binary, delete the extracted files (idempotent)."""
        if self._closed:
            return
        self._closed = True
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            if fmu.component:
                if not self._failed:
                    try:
                        fmu.terminate()
                    except Exception:
                        pass
                try:
                    fmu.freeInstance()
                except Exception:
                    pass
            else:
                try:
                    fmu.freeLibrary()
                except Exception:
                    pass
        if self._unzip_dir:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def __enter__(self) -> "VehicleFMU":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    time_s: float = 0.0
    _fmu_time: float = 0.0
    _state: VehicleState | None = None
    _failed: bool = False


# ----------------------------------------------------------------------------- FMI 2
class _Fmi2Logs:
    """fmpy's native logger proxy (which formats the variadic FMI 2 message) keeps one Python logger for
    the whole process; this dispatcher routes each message to its instance by componentEnvironment."""

    sinks: dict[int, deque] = {}
    _next_key = 1
    _callback = None

    @classmethod
    def register(cls, sink: deque) -> int:
        key = cls._next_key
        cls._next_key += 1
        cls.sinks[key] = sink
        return key

    @classmethod
    def callback(cls):
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        if cls._callback is None:
            def dispatch(env, instance_name, status, category, message):
                sink = cls.sinks.get(int(env or 0))
                text = _format_log(status, category, message)
                if sink is None:
                    log.info("FMU %s: %s", (instance_name or b"").decode("utf-8", "replace"), text)
                else:
                    sink.append(text)
            cls._callback = fmi2CallbackLoggerTYPE(dispatch)
        return cls._callback


class Fmi2VehicleFMU(VehicleFMU):
    """A vehicle FMU through the FMI 2.0 Co-Simulation calls (fmi2SetReal, fmi2DoStep, fmi2GetReal)."""

    fmi_version = 2
    set_inputs_call = "fmi2SetReal"
    _log_key: int | None = None

    @staticmethod
    def binary_folder() -> str:
        import fmpy

        return fmpy.platform

    def _new_slave(self, md):
        from fmpy.fmi2 import FMU2Slave

        return FMU2Slave(guid=md.guid, unzipDirectory=self._unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.instance_name)

    def _instantiate(self) -> None:
        from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions
        from fmpy.logging import addLoggerProxy

        fmu = self._fmu
        cb = fmi2CallbackFunctions()
        cb.logger = _Fmi2Logs.callback()
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._log_key = _Fmi2Logs.register(self.messages)
        cb.componentEnvironment = self._log_key
        addLoggerProxy(byref(cb))
        self._callbacks = cb
        self._call("fmi2Instantiate", lambda: fmu.instantiate(callbacks=cb, loggingOn=self.logging_on))

    def _enter_initialization(self, vrs: list[int], values: list[float]) -> None:
        fmu = self._fmu
        self._call("fmi2SetupExperiment", lambda: fmu.setupExperiment(startTime=0.0))
        self._call("fmi2SetReal (parameters)", lambda: fmu.setReal(vrs, values))
        self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", fmu.exitInitializationMode)

    def _bind_calls(self, dll) -> None:
        rw = ctypes.CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
        self._set_inputs = partial(rw(("fmi2SetReal", dll)), self._c, self._in_vrs, 3, self._in_values)
        self._get_outputs = partial(rw(("fmi2GetReal", dll)), self._c, self._out_vrs, self._n_out,
                                    self._out_values)
        self._do_step_fn = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)(("fmi2DoStep", dll))

    def _do_step(self, time_s: float, dt: float) -> int:
        return self._do_step_fn(self._c, time_s, dt, 1)

    def close(self) -> None:
        """As VehicleFMU.close, and the instance's log sink leaves the dispatcher."""
        super().close()
        if self._log_key is not None:
            _Fmi2Logs.sinks.pop(self._log_key, None)


# ----------------------------------------------------------------------------- FMI 3
class Fmi3VehicleFMU(VehicleFMU):
    """A vehicle FMU through the FMI 3.0 Co-Simulation calls (fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64)."""

    fmi_version = 3
    set_inputs_call = "fmi3SetFloat64"

    @staticmethod
    def binary_folder() -> str:
        import fmpy

        return fmpy.platform_tuple

    def _new_slave(self, md):
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave(guid=md.instantiationToken, unzipDirectory=self._unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.instance_name)

    def _instantiate(self) -> None:
        fmu = self._fmu
        sink = self.messages

        def on_log(env, status, category, message):
            sink.append(_format_log(status, category, message))
        self._call("fmi3InstantiateCoSimulation",
                   lambda: fmu.instantiate(loggingOn=self.logging_on, logMessage=on_log))

    def _enter_initialization(self, vrs: list[int], values: list[float]) -> None:
        fmu = self._fmu
        self._call("fmi3SetFloat64 (parameters)", lambda: fmu.setFloat64(vrs, values))
        self._call("fmi3EnterInitializationMode", lambda: fmu.enterInitializationMode(startTime=0.0))
        self._call("fmi3ExitInitializationMode", fmu.exitInitializationMode)

    def _bind_calls(self, dll) -> None:
        rw = ctypes.CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double), c_size_t)
        self._set_inputs = partial(rw(("fmi3SetFloat64", dll)), self._c, self._in_vrs, 3, self._in_values, 3)
        self._get_outputs = partial(rw(("fmi3GetFloat64", dll)), self._c, self._out_vrs, self._n_out,
                                    self._out_values, self._n_out)
        self._do_step_fn = ctypes.CFUNCTYPE(
            c_int, c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool), POINTER(c_bool),
            POINTER(c_double))(("fmi3DoStep", dll))
        self._event, self._terminate, self._early = c_bool(), c_bool(), c_bool()
        self._last_time = c_double()
        self._step_refs = (byref(self._event), byref(self._terminate), byref(self._early),
                           byref(self._last_time))

    def _do_step(self, time_s: float, dt: float) -> int:
        return self._do_step_fn(self._c, time_s, dt, True, *self._step_refs)
