"""Building the FMUs ncs ships from their C sources, into a cache keyed by a hash of the sources.

`fmus/<name>/` holds a model's `model.c` and `modelDescription.xml`; `fmus/common/cosim.c` is the
FMI 2.0 co-simulation interface they share; the package ships them (ncs/shipped/). A build writes
`vars.h` from the model description (value references, causality, names, start values: the XML is
the one place they are declared), compiles one shared library with gcc against the FMI headers
FMPy ships, zips it with the model description and checks the result with FMPy's validator. The
file is named by the hash of everything that goes into it, so unchanged sources are never rebuilt
and changed ones always are, and a fresh clone or install builds on first use with no manual step.
Builds are kept in the user's cache directory, which every installation of ncs of that user
shares: one of other sources (another version, a checkout being edited) never removes this one's.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from platformdirs import user_cache_dir

from ncs.errors import RunError
from ncs.shipped import folder as shipped_folder

if TYPE_CHECKING:
    from fmpy.model_description import ModelDescription

SOURCES = shipped_folder("fmus")
COMMON = SOURCES / "common"
# -ffp-contract=off: gcc fuses a*b+c into one FMA by default where the CPU has it (always on
# aarch64), which rounds once instead of twice; with it off, and no fast-math, every machine
# runs the same IEEE-754 operations and the plant integrates to the same bits
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared", "-fvisibility=hidden",
          "-Wall", "-Wextra", "-Werror=implicit-function-declaration")
CACHE_VARIABLE = "NCS_FMU_CACHE"


class BuildError(RunError):
    """A shipped FMU could not be built; the message names the model and what failed."""


@dataclass(frozen=True)
class Built:
    name: str
    path: Path
    rebuilt: bool  # False when the cache already held these sources' build


def cache_dir() -> Path:
    """Where built FMUs go: $NCS_FMU_CACHE, else fmus/ in the user's cache directory (on Linux
    $XDG_CACHE_HOME/ncs/fmus, by default ~/.cache/ncs/fmus)."""
    return Path(os.environ.get(CACHE_VARIABLE) or Path(user_cache_dir("ncs")) / "fmus")


def shipped() -> list[str]:
    """Names of the models in fmus/ (each a directory with a modelDescription.xml)."""
    if not SOURCES.is_dir():
        return []
    return sorted(p.parent.name for p in SOURCES.glob("*/modelDescription.xml"))


def _inputs(name: str) -> list[Path]:
    return sorted(p for d in (SOURCES / name, COMMON) for p in d.iterdir() if p.is_file())


def source_hash(name: str) -> str:
    """SHA-256 over the model's and the common sources, the compiler flags and the FMI headers' version."""
    import fmpy

    h = hashlib.sha256()
    h.update(f"{name}\0{' '.join(CFLAGS)}\0fmpy {fmpy.__version__}\0{fmpy.platform}\0".encode())
    for path in _inputs(name):
        h.update(f"{path.relative_to(SOURCES)}\0".encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def build(name: str, cache: Path | None = None) -> Built:
    """The model's .fmu in the cache, built first if these sources have not been built yet."""
    if name not in shipped():
        raise BuildError(f"fmus/{name}: no such model to build; the shipped models are: "
                         f"{', '.join(shipped()) or '(none)'}")
    cache = cache or cache_dir()
    target = cache / f"{name}-{source_hash(name)[:16]}.fmu"
    if target.is_file():
        return Built(name, target, rebuilt=False)
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache, prefix=f".{name}-") as tmp:
        staged = _compile_and_pack(name, Path(tmp))
        # atomic: a concurrent build of the same sources writes the same bytes, and a reader
        # never sees a half-written file
        os.replace(staged, target)
    return Built(name, target, rebuilt=True)


def _compile_and_pack(name: str, work: Path) -> Path:
    import fmpy
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    source = SOURCES / name
    try:
        md = read_model_description(str(source), validate=True)
    except Exception as exc:  # noqa: BLE001 - FMPy raises bare Exceptions for schema problems
        raise BuildError(f"fmus/{name}/modelDescription.xml: not a valid FMI 2.0 model description ({exc})") from None
    if md.coSimulation is None:
        raise BuildError(f"fmus/{name}/modelDescription.xml: declares no <CoSimulation>; ncs builds co-simulation FMUs")
    identifier = md.coSimulation.modelIdentifier
    (work / "vars.h").write_text(_vars_header(name, md))
    binary_dir = work / "binaries" / fmpy.platform
    binary_dir.mkdir(parents=True)
    library = binary_dir / f"{identifier}{fmpy.sharedLibraryExtension}"
    headers = Path(fmpy.__file__).parent / "c-code"
    command = ["gcc", *CFLAGS, f"-I{work}", f"-I{COMMON}", f"-I{headers}", "-o", str(library),
               str(source / "model.c"), "-lm"]
    try:
        result = subprocess.run(check=False, args=command, capture_output=True, text=True, timeout=120)
    except FileNotFoundError:
        raise BuildError(f"fmus/{name}: gcc is not installed; install it (apt-get install gcc) "
                         "to build the shipped FMUs") from None
    if result.returncode != 0:
        raise BuildError(f"fmus/{name}: gcc failed (exit {result.returncode}):\n{result.stderr.strip()}")
    staged = work / f"{name}.fmu"
    with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(source / "modelDescription.xml", "modelDescription.xml")
        zf.write(library, f"binaries/{fmpy.platform}/{library.name}")
    problems = validate_fmu(str(staged))
    if problems:
        raise BuildError(f"fmus/{name}: the built FMU fails validation:\n  " + "\n  ".join(problems))
    return staged


def _vars_header(name: str, md: ModelDescription) -> str:
    """vars.h: the model description as C, so model.c and cosim.c never restate it."""
    variables = sorted(md.modelVariables, key=lambda v: v.valueReference)
    for index, v in enumerate(variables):
        if v.type != "Real":
            raise BuildError(f"fmus/{name}/modelDescription.xml: {v.name} is {v.type}; the shared "
                             "co-simulation code handles Real variables only")
        if v.valueReference != index:
            raise BuildError(f"fmus/{name}/modelDescription.xml: value references must be 0, 1, 2, ... in "
                             f"order; {v.name} has {v.valueReference} where {index} was expected")
        if not v.name.isidentifier():
            raise BuildError(f"fmus/{name}/modelDescription.xml: {v.name!r} is not a C identifier")
    if "max_step" not in {v.name for v in variables}:
        raise BuildError(f"fmus/{name}/modelDescription.xml: needs a parameter max_step (the RK4 sub-step)")
    codes = {"input": "i", "output": "o", "parameter": "p", "local": "l"}
    lines = [
        f"/* Generated by ncs from fmus/{name}/modelDescription.xml; do not edit. */",
        "#include <stddef.h>",
        f'#define MODEL_GUID "{md.guid}"',
        f'#define MODEL_IDENTIFIER "{md.coSimulation.modelIdentifier}"',
        f"#define NREALS {len(variables)}",
        "enum { " + ", ".join(f"VR_{v.name} = {v.valueReference}" for v in variables) + " };",
        "/* i input, o output, p parameter, l local */",
        "static const char CAUSALITY[NREALS] = {" + ", ".join(f"'{codes[v.causality]}'" for v in variables) + "};",
        "static const double START[NREALS] = {" + ", ".join(repr(float(v.start or 0.0)) for v in variables) + "};",
        "static const char *const NAMES[NREALS] = {" + ", ".join(f'"{v.name}"' for v in variables) + "};",
    ]
    return "\n".join(lines) + "\n"
