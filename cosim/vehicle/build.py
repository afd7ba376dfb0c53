"""Build the vehicle FMUs from fmu/ with the system C compiler.

Each model folder (fmu/<model>/: model.c, config.h, FMI2.xml, FMI3.xml) is
compiled (a variant's folder has no model.c: it builds another model's with its
own config.h, which switches the variant on; MODEL_SOURCE) with the shared FMI wrappers (fmu/common/) into an FMI 2.0 and an
FMI 3.0 Co-Simulation FMU in fmu/build/. The FMI headers are the ones fmpy
ships. The build is reproducible: fixed flags, source paths mapped away, no
build id, zip entries sorted with fixed timestamps and permissions.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from cosim import paths
from cosim.errors import CosimError, MissingPartError

#: model folder under fmu/ -> file-name stem of its FMUs in fmu/build/
MODELS: dict[str, str] = {"vehicle": "vehicle", "dynamic_bicycle": "dynamic-bicycle", "vehicle_cg": "vehicle-cg"}
#: a variant -> the model folder whose model.c it compiles (with the variant's config.h)
MODEL_SOURCE: dict[str, str] = {"vehicle_cg": "vehicle"}
FMI_VERSIONS = (2, 3)
#: fixed zip timestamp (the earliest a zip can hold) so that rebuilding gives the same bytes
ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra")


class FmuBuildError(CosimError):
    """The C compiler failed on fmu/ sources (the message holds its output)."""


@dataclass(frozen=True)
class BuildResult:
    path: Path
    built: bool  # False when it was already up to date


def fmu_path(model: str = "vehicle", fmi_version: int = 2) -> Path:
    """Where the FMU of `model` for FMI `fmi_version` is built."""
    _check_model(model, fmi_version)
    return paths.FMU_BUILD_DIR / f"{MODELS[model]}-fmi{fmi_version}.fmu"


def _check_model(model: str, fmi_version: int) -> None:
    if model not in MODELS:
        raise CosimError(f"unknown built-in vehicle model {model!r}; known: {', '.join(sorted(MODELS))}")
    if fmi_version not in FMI_VERSIONS:
        raise CosimError(f"FMI version {fmi_version!r} is not supported; use 2 or 3")


def model_c(model: str) -> Path:
    """The model.c a model compiles: its own, or for a variant the one of MODEL_SOURCE."""
    return paths.FMU_DIR / MODEL_SOURCE.get(model, model) / "model.c"


def source_files(model: str, fmi_version: int) -> list[Path]:
    """Every file the FMU is made from (a change in any of them makes it stale)."""
    model_dir = paths.FMU_DIR / model
    common = paths.FMU_DIR / "common"
    files = [model_c(model), model_dir / "config.h", model_dir / f"FMI{fmi_version}.xml",
             common / "model.h", common / "instance.h", common / "mathutil.h", common / f"fmi{fmi_version}.c", Path(__file__)]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise MissingPartError(f"FMU sources missing: {', '.join(missing)} (is the fmu/ folder complete?)")
    return files


def is_stale(model: str = "vehicle", fmi_version: int = 2) -> bool:
    """True when the FMU is missing or older than one of its sources."""
    target = fmu_path(model, fmi_version)
    if not target.is_file():
        return True
    built = target.stat().st_mtime
    return any(f.stat().st_mtime > built for f in source_files(model, fmi_version))


def find_compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on PATH."""
    candidates = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for name in candidates:
        found = shutil.which(name)
        if found:
            return found
    raise MissingPartError(
        f"no C compiler found (looked for {', '.join(candidates)} on PATH): the vehicle FMU is built from C "
        "sources; install one, e.g. `apt-get install gcc` (Debian/Ubuntu) or `dnf install gcc`, or set CC")


def fmi_headers_dir() -> Path:
    """The FMI 2.0 / 3.0 headers shipped with fmpy (fmpy/c-code)."""
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    needed = ["fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h",
              "fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"]
    if not all((d / h).is_file() for h in needed):
        raise MissingPartError(f"FMI headers not found in {d}: reinstall fmpy (`pip install --force-reinstall fmpy`)")
    return d


def platform_folder(fmi_version: int) -> str:
    """binaries/<folder> for this machine: FMI 2 names (linux64) or FMI 3 tuples (x86_64-linux)."""
    import fmpy

    return fmpy.platform if fmi_version == 2 else fmpy.platform_tuple


@contextmanager
def _build_lock():
    """Serialise builds across processes (parallel test workers, concurrent runs)."""
    paths.FMU_BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with open(paths.FMU_BUILD_DIR / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def compile_library(model: str, fmi_version: int, out: Path) -> None:
    """Compile model.c + the FMI wrapper into the shared library `out`."""
    cc = find_compiler()
    headers = fmi_headers_dir()
    model_dir = paths.FMU_DIR / model
    common = paths.FMU_DIR / "common"
    cmd = [cc, *CFLAGS,
           f"-ffile-prefix-map={paths.FMU_DIR.resolve()}=fmu",
           f"-ffile-prefix-map={headers}=fmi-headers",
           f"-I{common}", f"-I{model_dir}", f"-I{headers}",   # config.h: the model folder's (model.h includes it)
           str(model_c(model)), str(common / f"fmi{fmi_version}.c"),
           "-o", str(out), "-lm"]
    if sys.platform.startswith("linux"):
        cmd.insert(len(CFLAGS) + 1, "-Wl,--build-id=none")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError(f"building the {model} FMU (FMI {fmi_version}) failed:\n$ {' '.join(cmd)}\n"
                            f"{proc.stdout}{proc.stderr}")


def source_members(model: str, fmi_version: int) -> dict[str, bytes]:
    """sources/ of the FMU, so that any FMI tool can compile it for another platform
    (FMI 2: listed in the modelDescription; FMI 3: sources/buildDescription.xml)."""
    files = [f for f in source_files(model, fmi_version) if f.suffix in (".c", ".h")]
    members = {f"sources/{f.name}": f.read_bytes() for f in files}
    if fmi_version == 3:
        members["sources/buildDescription.xml"] = (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model}">\n'
            '    <SourceFileSet language="C99">\n'
            '      <SourceFile name="model.c"/>\n'
            '      <SourceFile name="fmi3.c"/>\n'
            '    </SourceFileSet>\n'
            '  </BuildConfiguration>\n'
            '</fmiBuildDescription>\n').encode()
    return members


def write_fmu_zip(target: Path, members: dict[str, bytes]) -> None:
    """Write an FMU archive reproducibly: sorted entries, fixed time and permissions."""
    with zipfile.ZipFile(target, "w") as zf:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, so the permissions below are honoured
            mode = 0o755 if name.startswith("binaries/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            zf.writestr(info, members[name], compresslevel=9)


def build_fmu(model: str = "vehicle", fmi_version: int = 2, *, force: bool = False) -> BuildResult:
    """Build fmu/build/<model>-fmi<version>.fmu if missing, stale or forced."""
    target = fmu_path(model, fmi_version)
    with _build_lock():
        if not force and not is_stale(model, fmi_version):
            return BuildResult(target, built=False)
        source_files(model, fmi_version)
        from fmpy.validation import validate_fmu

        lib_name = model + (".dll" if os.name == "nt" else ".dylib" if sys.platform == "darwin" else ".so")
        with tempfile.TemporaryDirectory(dir=paths.FMU_BUILD_DIR, prefix=".tmp-") as tmp:
            lib = Path(tmp) / lib_name
            compile_library(model, fmi_version, lib)
            members = {
                "modelDescription.xml": (paths.FMU_DIR / model / f"FMI{fmi_version}.xml").read_bytes(),
                f"binaries/{platform_folder(fmi_version)}/{lib_name}": lib.read_bytes(),
                **source_members(model, fmi_version),
            }
            partial = Path(tmp) / target.name
            write_fmu_zip(partial, members)
            problems = validate_fmu(str(partial))
            if problems:
                raise FmuBuildError(f"the built {model} FMU (FMI {fmi_version}) does not validate; fix "
                                    f"fmu/{model}/FMI{fmi_version}.xml:\n  " + "\n  ".join(problems))
            os.replace(partial, target)
    return BuildResult(target, built=True)


def ensure_fmu(model: str = "vehicle", fmi_version: int = 2) -> Path:
    """The path of a built-in FMU, building it first when missing or older than its sources."""
    return build_fmu(model, fmi_version, force=False).path


def build_all(fmi_versions: tuple[int, ...] = FMI_VERSIONS, *, force: bool = False,
              models: tuple[str, ...] | None = None) -> list[BuildResult]:
    """Build every built-in model for the given FMI versions."""
    return [build_fmu(m, v, force=force) for m in (models or tuple(MODELS)) for v in fmi_versions]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
