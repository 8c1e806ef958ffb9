"""Which code a scenario or a recording may run: a plug-in's module is imported only when the user said so.

A scenario file and a recording are data. A "module:Class" value in one (`scheme.kind`,
`channel.delay.kind`, `channel.loss.kind`, `plant.disturbance.kind`, `network.kind`) names code that
runs when its module is imported, so ncs imports it only when

* it is an installed plug-in: a distribution on sys.path registers the module in the entry-point
  group the key reads (`ncs.schemes` for `scheme.kind`, `ncs.delays`, `ncs.losses`,
  `ncs.disturbances`, `ncs.networks`), as `pip install` of a plug-in does, or
* the user allows the module for this command: `--allow-plugin MODULE` (every command that loads
  a scenario or a recording), `NCS_ALLOW_PLUGINS=MOD1,MOD2` in the environment, or
  `ncs.load(..., plugins=[...])` in Python. Allowing a package allows the modules inside it.

Anything else is refused before a byte of it runs: a ScenarioError naming the key, the module and
how to allow it. The allowance lives in the environment (`allow` writes it there), so every process
a command starts (the roles of `ncs up`, a sweep's workers) is allowed what the command was.

Nothing is imported from the current folder implicitly: `python -m ncs`, `python -c`, a notebook
and a PYTHONPATH with an empty entry all put that folder on sys.path, and a module a scenario
happened to be opened beside must not run, nor shadow an installed plug-in (entry points found in
the current folder are not read, and an installed plug-in is imported with that folder off
sys.path). A module the user allowed by name is imported from wherever sys.path finds it, the
current folder included (a notebook's own scheme beside it): naming it is the user's word. The
processes a command starts are given the folders its allowed plug-ins came from (`folders`), so
they find the same code whatever their working folder.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager, nullcontext
from importlib import metadata
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from ncs.errors import ScenarioError

ENV = "NCS_ALLOW_PLUGINS"  # modules allowed to be imported, separated by commas
# the entry-point group of each kind of plug-in: NAME = "module:Class"
SCHEMES = "ncs.schemes"
DELAYS = "ncs.delays"
LOSSES = "ncs.losses"
DISTURBANCES = "ncs.disturbances"
NETWORKS = "ncs.networks"

T = TypeVar("T")


def _is_module_name(name: str) -> bool:
    return bool(name) and all(part.isidentifier() for part in name.split("."))


def _names(text: str, where: str) -> frozenset[str]:
    """The module names of a comma-separated list; a ScenarioError naming `where` for one that is none."""
    names = frozenset(part.strip() for part in text.split(",") if part.strip())
    bad = sorted(n for n in names if not _is_module_name(n))
    if bad:
        raise ScenarioError(f"{where}: {bad[0]!r} is not a module name (dotted identifiers, e.g. my_scheme or "
                            "lab.schemes; separate several with commas)")
    return names


def allowed() -> frozenset[str]:
    """The modules the user allowed for this command (NCS_ALLOW_PLUGINS, which `allow` extends)."""
    return _names(os.environ.get(ENV, ""), ENV)


def allow(modules: Iterable[str], where: str = "--allow-plugin") -> None:
    """Allow `modules` (and the modules inside them) to be imported for the rest of this process and
    by every process it starts: they are added to NCS_ALLOW_PLUGINS in its environment."""
    given = _names(",".join(modules), where)
    if given:
        os.environ[ENV] = ",".join(sorted(allowed() | given))


def _inside(module: str, allowances: Iterable[str]) -> bool:
    return any(module == a or module.startswith(a + ".") for a in allowances)


def _is_here(entry: str, here: str) -> bool:
    """Whether a sys.path entry is the current folder ('' is, and so is its path, however spelled)."""
    try:
        return entry == "" or os.path.samefile(entry, here)
    except OSError:
        return False


@contextmanager
def _without_current_folder() -> Iterator[list[str]]:
    """sys.path without the current folder while a plug-in is looked for or imported, then as it was
    (entries the import itself added kept); yields the path searched."""
    here = os.getcwd()
    removed = [(i, p) for i, p in enumerate(sys.path) if _is_here(p, here)]
    for i, _ in reversed(removed):
        del sys.path[i]
    try:
        yield list(sys.path)
    finally:
        for i, p in removed:
            sys.path.insert(i, p)


def registered(group: str) -> frozenset[str]:
    """The modules installed distributions register in the entry-point group `group` (read from their
    metadata, nothing imported; a distribution in the current folder does not count)."""
    with _without_current_folder() as path:
        return frozenset(ep.module for dist in metadata.distributions(path=path)
                         for ep in dist.entry_points if ep.group == group)


class NotAllowed(ScenarioError):
    """A "module:Class" value whose module is neither installed as a plug-in nor allowed: nothing of
    it was imported. The message names the key, the module and how to allow it."""

    def __init__(self, key: str, value: str, module: str, group: str) -> None:
        super().__init__(_refusal(key, value, module, group))
        self.module = module


def _refusal(key: str, value: str, module: str, group: str) -> str:
    """Why `module` was not imported, and the three ways to allow it."""
    return (f'{key} = "{value}": module {module!r} is neither an installed ncs plug-in (entry-point group {group}) '
            f"nor allowed, so nothing of it was imported; if you trust its code, pass --allow-plugin {module} "
            f'(or set {ENV}={module}, or ncs.load(..., plugins=["{module}"]))')


def load_class(key: str, value: str, base: type[T], group: str) -> type[T]:
    """The class a "module:Class" value names, a subclass of `base`, imported only when its module is
    allowed or registered in `group`; else a ScenarioError naming `key`, the module and how to allow it."""
    module_name, _, class_name = value.partition(":")
    where = f'{key} = "{value}"'
    named = _inside(module_name, allowed())
    if not (named or module_name in registered(group)):
        raise NotAllowed(key, value, module_name, group)
    try:
        with nullcontext() if named else _without_current_folder():
            module = importlib.import_module(module_name)
    except ScenarioError as exc:  # a plug-in that breaks a rule of ncs's at import: the rule, said once
        raise ScenarioError(f"{where}: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - a user's module: whatever it raises on import is theirs to see
        hint = "put its folder on PYTHONPATH, or install it"
        raise ScenarioError(f"{where}: cannot import module {module_name!r} ({type(exc).__name__}: {exc}); "
                            f"{hint}") from None
    found = getattr(module, class_name, None)
    if not (isinstance(found, type) and issubclass(found, base)):
        raise ScenarioError(f"{where}: module {module_name!r} has no class {class_name!r} that subclasses "
                            f"ncs.{base.__name__}")
    return found


MAIN = "__main__"  # the module a notebook's cells, or the script being run, define their classes in


def refuse_main(key: str, value: str, command: str) -> None:
    """A ScenarioError when the "module:Class" `value` of `key` names a class of `__main__`: it exists
    in this process alone (a notebook cell, or the script being run), and the processes `command`
    starts import their plug-ins by module name, where `__main__` is their own. Said before any of
    them starts, with what to do: a class in a module beside the notebook is found by every process."""
    module_name, _, class_name = value.partition(":")
    if module_name != MAIN:
        return
    stem = "".join(f"_{c.lower()}" if c.isupper() else c for c in class_name).lstrip("_") or "my_scheme"
    raise ScenarioError(
        f'{key} = "{value}": the class is defined in __main__ (a notebook cell or the script being run), which only '
        f"this process has; {command} runs it in processes of their own, which cannot import it, so none was "
        f"started. Move the class to a module beside the notebook (e.g. {stem}.py), import it from there and give "
        f'the class itself ({{"{key}": {class_name}}}) or "{stem}:{class_name}" allowed (plugins=["{stem}"], '
        f"--allow-plugin {stem}); ncs.simulate runs the class as it is")


def refuse_main_in(values: Mapping[str, Any], command: str, prefix: str = "") -> None:
    """`refuse_main` for every "module:Class" value of a scenario's tables (`values`, as its
    model_dump gives them), whichever key holds it: every one is imported by the processes."""
    for key, value in values.items():
        items = value if isinstance(value, list) else [value]
        for item in items:
            if isinstance(item, Mapping):
                refuse_main_in(item, command, f"{prefix}{key}.")
            elif isinstance(item, str) and _is_module_name(item.partition(":")[2]):
                refuse_main(f"{prefix}{key}", item, command)


def named(cls: type) -> tuple[str, str]:
    """("module:Class", module) for a class given as a value of a "module:Class" key, so it is found
    by that name in this process and in those it starts; a ScenarioError for a class no module
    names (a nested or local class, or one since redefined under its name)."""
    module_name, qualname = cls.__module__, cls.__qualname__
    module = sys.modules.get(module_name)
    if "." in qualname or module is None or getattr(module, qualname, None) is not cls:
        raise ScenarioError(f"{cls.__module__}.{qualname}: not found as {qualname!r} in module {module_name!r} "
                            "(a class inside a function or another class, or redefined since): define it at the "
                            "top level of a module and give that class")
    return f"{module_name}:{qualname}", module_name


def folders() -> list[str]:
    """The folders (absolute) that the allowed plug-ins imported in this process came from, for the
    PYTHONPATH of a process this one starts (a role of `ncs up`): it imports the same code whatever
    its working folder, the current one included (roles start with `python -P`)."""
    out: list[str] = []
    for name in sorted(allowed()):
        top = sys.modules.get(name.partition(".")[0])
        file = getattr(top, "__file__", None)
        # a module's file, or each folder of a package (a namespace package, a folder without
        # __init__.py, has no file): the folder above it is where it is found
        places = [Path(file).resolve()] if file else [Path(p, "__init__.py").resolve()
                                                       for p in getattr(top, "__path__", ())]
        for path in places:
            folder = str(path.parent.parent if path.name == "__init__.py" else path.parent)
            if folder not in out:
                out.append(folder)
    return out


def pythonpath(existing: str) -> str:
    """PYTHONPATH for a started process: `folders()` first, then the `existing` entries but the empty
    ones (an empty entry would be that process's working folder)."""
    entries = [*folders(), *(e for e in existing.split(os.pathsep) if e)]
    return os.pathsep.join(dict.fromkeys(entries))


class Params(BaseModel):
    """A plug-in's own parameters: subclass it as the class's `Params` and give each one a field
    (a type, a default or none: required). The scenario's `params` table is validated by it; a key
    it does not declare is refused."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class PlugIn:
    """What every kind of plug-in class declares: its parameters' model (none by default)."""

    Params: ClassVar[type[Params]] = Params


P = TypeVar("P", bound=PlugIn)


def parameters(key: str, kind: str, cls: type[PlugIn], given: dict[str, Any] | None) -> Params:
    """`given` (the scenario's `key` table) validated by `cls.Params`: a ScenarioError of one line
    naming the parameter's key and its rule when it breaks one."""
    model = cls.Params
    try:
        return model.model_validate(given or {})
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join([key, *(str(p) for p in error["loc"])])
        declared = ", ".join(model.model_fields) or "none"
        if error["type"] == "extra_forbidden":
            raise ScenarioError(f"{where}: {kind} takes no parameter {error['loc'][-1]!r} (its parameters: "
                                f"{declared})") from None
        if error["type"] == "missing":
            raise ScenarioError(f"{where}: {kind} needs this parameter (its parameters: {declared})") from None
        raise ScenarioError(f"{where} = {error.get('input')!r}: {error['msg'].removeprefix('Value error, ')} "
                            f"(a parameter of {kind})") from None


class Registry(Generic[P]):
    """One variation point's classes: the built-in ones by name (exactly the names of `names`, the
    scenario's one list of them), a user's by "module:Class", imported only as `load_class` allows."""

    def __init__(self, key: str, base: type[P], group: str, names: tuple[str, ...],
                 built_in: dict[str, type[P]]) -> None:
        if tuple(built_in) != names:
            raise TypeError(f"{key}: the built-in classes {tuple(built_in)} are not the kinds {names}")
        self.key, self.base, self.group, self.built_in = key, base, group, built_in

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.built_in)

    def find(self, kind: str) -> type[P]:
        """The class of `kind`: built in, or a user's "module:Class" (refused unless allowed or installed)."""
        found = self.built_in.get(kind)
        return found if found is not None else load_class(self.key, kind, self.base, self.group)

    def resolve(self, kind: str, given: dict[str, Any] | None) -> tuple[type[P], Params]:
        """The class of `kind` and its parameters, `given` validated by its Params model (errors
        name `<point>.params.<name>`)."""
        cls = self.find(kind)
        return cls, parameters(self.key.rpartition(".")[0] + ".params", kind, cls, given)
