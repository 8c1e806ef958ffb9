"""Building the FMUs ncs ships from their C sources, into a cache keyed by a hash of the sources.

`fmus/<name>/` holds a model's `model.c` and its FMI 2.0 `modelDescription.xml`; `fmus/common/`
the co-simulation code they share (core.c, with the FMI 2.0 API in fmi2.c and the FMI 3.0 API in
fmi3.c); the package ships them (ncs/shipped/). Each model is built twice from the same sources:
as `<name>` (FMI 2.0) and as `<name>-fmi3` (FMI 3.0, its model description written from the 2.0
one), so both run the same arithmetic. A build writes `vars.h` from the model description (value
references, causality, names, start values, the FMI version: the XML is the one place they are
declared), compiles one shared library with gcc against the FMI headers FMPy ships, zips it with
the model description and checks the result with FMPy's validator. The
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
import xml.etree.ElementTree as ET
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
FMI3_SUFFIX = "-fmi3"  # fmus/<name>-fmi3: the model built as an FMI 3.0 FMU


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


def models() -> list[str]:
    """Names of the models in fmus/ (each a directory with a modelDescription.xml)."""
    if not SOURCES.is_dir():
        return []
    return sorted(p.parent.name for p in SOURCES.glob("*/modelDescription.xml"))


def shipped() -> list[str]:
    """Every FMU that can be built: each model as FMI 2.0 (`<name>`) and as FMI 3.0 (`<name>-fmi3`)."""
    return [variant for name in models() for variant in (name, name + FMI3_SUFFIX)]


def _split(name: str) -> tuple[str, int]:
    """An FMU's name -> (its model, its FMI major version)."""
    if name.endswith(FMI3_SUFFIX):
        return name.removesuffix(FMI3_SUFFIX), 3
    return name, 2


def _inputs(name: str) -> list[Path]:
    model, _ = _split(name)
    return sorted(p for d in (SOURCES / model, COMMON) for p in d.iterdir() if p.is_file())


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

    model, version = _split(name)
    source = SOURCES / model
    try:
        md = read_model_description(str(source), validate=True)
    except Exception as exc:  # noqa: BLE001 - FMPy raises bare Exceptions for schema problems
        raise BuildError(f"fmus/{model}/modelDescription.xml: not a valid FMI 2.0 model description ({exc})") from None
    if md.coSimulation is None:
        raise BuildError(f"fmus/{model}/modelDescription.xml: declares no <CoSimulation>; ncs builds co-simulation FMUs")
    identifier = md.coSimulation.modelIdentifier
    description = work / "modelDescription.xml"
    if version == 3:
        description.write_bytes(_fmi3_description(source / "modelDescription.xml"))
    else:
        description.write_bytes((source / "modelDescription.xml").read_bytes())
    (work / "vars.h").write_text(_vars_header(model, md, version))
    binary_dir = work / "binaries" / (fmpy.platform_tuple if version == 3 else fmpy.platform)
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
        zf.write(description, "modelDescription.xml")
        zf.write(library, library.relative_to(work).as_posix())
    problems = validate_fmu(str(staged))
    if problems:
        raise BuildError(f"fmus/{name}: the built FMU fails validation:\n  " + "\n  ".join(problems))
    return staged


def _vars_header(name: str, md: ModelDescription, version: int) -> str:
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
        f"#define FMI_VERSION {version}",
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


def _fmi3_description(fmi2_xml: Path) -> bytes:
    """The FMI 3.0 model description of a shipped model, written from its FMI 2.0 one: the same
    variables (Real becomes Float64), value references, start values and instantiation token."""
    old = ET.parse(fmi2_xml).getroot()
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "instantiationToken": old.attrib["guid"],
        **{k: old.attrib[k] for k in ("modelName", "description", "generationTool", "variableNamingConvention")
           if k in old.attrib}})
    cosim = old.find("CoSimulation")
    assert cosim is not None  # the caller checked <CoSimulation>
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cosim.attrib["modelIdentifier"], "canHandleVariableCommunicationStepSize": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "false",
        "canSerializeFMUState": "false", "providesDirectionalDerivatives": "false"})
    experiment = old.find("DefaultExperiment")
    if experiment is not None:
        ET.SubElement(root, "DefaultExperiment", dict(experiment.attrib))
    variables = ET.SubElement(root, "ModelVariables")
    outputs = []
    count = 0
    for v in old.iter("ScalarVariable"):
        real = v.find("Real")
        attrs: dict[str, str] = {k: v.attrib[k] for k in ("name", "valueReference", "description", "causality", "variability",
                                          "initial") if k in v.attrib}
        if real is not None and "start" in real.attrib:
            attrs["start"] = real.attrib["start"]
        ET.SubElement(variables, "Float64", attrs)
        if v.attrib.get("causality") == "output":
            outputs.append(v.attrib["valueReference"])
        count += 1
    # FMI 3.0 asks for the independent variable; fmi3.c answers for the value reference after the last
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": str(count), "causality": "independent",
                                         "variability": "continuous", "description": "simulation time (s)"})
    structure = ET.SubElement(root, "ModelStructure")
    for tag in ("Output", "InitialUnknown"):
        for vr in outputs:
            ET.SubElement(structure, tag, {"valueReference": vr})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
