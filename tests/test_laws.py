"""Every variation point a registered plug-in (docs/plugins.md): a user's delay law, loss law and
disturbance, each "module:Class" with its own parameters (examples/own_laws.py), run in `ncs sim` and
in the roles of `ncs up` to the same digest; a plug-in not allowed is refused before anything runs,
nothing of it imported; a wrong parameter is one line naming its key, exit 2. The registries hold
exactly the scenario's one list of built-in names, and the channel's laws compose in `channel.order`."""

from __future__ import annotations

import json
import os
import subprocess
import tomllib
from pathlib import Path

import pytest

import ncs
from ncs import scenario
from ncs.network import delay, loss, models
from ncs.network.channel import laws
from ncs.network.laws import Fate
from ncs.plants import disturbance
from ncs.plants.model import design_for
from ncs.roles.frames import Packet
from ncs.scheme import schemes

from support import ROOT, leftovers, ncs_command, new_run_id

EXAMPLE = ROOT / "examples" / "own_laws.toml"
MODULE = "own_laws"


def _run(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    """`args` in `cwd`, the example's folder on PYTHONPATH (as its commands say), nothing allowed beforehand."""
    clean = {k: v for k, v in os.environ.items() if k not in ("NCS_ALLOW_PLUGINS", "PYTHONPATH")}
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=240, check=False,
                          env={**clean, "PYTHONPATH": str(ROOT / "examples"), **env})


def _one_line(done: subprocess.CompletedProcess[str]) -> str:
    """Exit 2 and one line on stderr, no traceback: that line."""
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    return lines[0]


def test_the_registries_hold_the_scenarios_one_list_of_built_in_names() -> None:
    assert delay.DELAYS.names == scenario.DELAY_KINDS
    assert loss.LOSSES.names == scenario.LOSS_KINDS
    assert disturbance.DISTURBANCES.names == scenario.DISTURBANCE_KINDS
    assert schemes.SCHEMES.names == scenario.SCHEME_KINDS
    assert models.NETWORKS.names == scenario.NETWORK_KINDS
    keys = (ROOT / "docs" / "scenario-keys.md").read_text()
    for kind in scenario.DISTURBANCE_KINDS + scenario.SCHEME_KINDS:  # validation's rule, as the reference prints it
        assert f'\\"{kind}\\"' in keys or f'"{kind}"' in keys, kind


@pytest.mark.timeout(300)
def test_the_example_laws_run_in_sim_and_in_the_roles_of_up_to_one_digest(tmp_path: Path) -> None:
    sim = _run(ncs_command("sim", EXAMPLE, "--allow-plugin", MODULE, "--json"), tmp_path)
    assert sim.returncode == 0, sim.stderr
    summary = json.loads(sim.stdout)
    mode = summary["modes"][0]
    sc = scenario.load(EXAMPLE)[0]
    # each law acted: the slow path's D ticks (past the 0.04 s deadline) were all dropped, the fast
    # path's 0.01 s delivered; and the gusts moved z (without them: another trace)
    assert sc.max_delay_ticks * sc.dt > 0.04
    assert mode["lost"] > 0 and set(map(int, mode["delay_ticks"])) == {sc.delay_ticks(0.01)}, mode
    calm = _run(ncs_command("sim", EXAMPLE, "--allow-plugin", MODULE, "--json", "--set", "plant.disturbance.bound=0"),
                tmp_path)
    assert calm.returncode == 0 and json.loads(calm.stdout)["digest"] != summary["digest"], calm.stderr
    run_id = new_run_id("laws")
    up = _run(ncs_command("up", EXAMPLE, "--allow-plugin", MODULE, "--json", "--run-id", run_id, "--join-timeout", "60"),
              tmp_path)
    assert up.returncode == 0, up.stderr
    assert json.loads(up.stdout)["digest"] == summary["digest"]
    assert not leftovers(run_id)


@pytest.mark.parametrize("key, value", [
    ("channel.delay", '{kind="tmp_marker_laws:TwoLevel",params={short=0.01}}'),
    ("channel.loss", '{kind="tmp_marker_laws:Deadline",params={deadline=0.04}}'),
    ("plant.disturbance", '{kind="tmp_marker_laws:Gust",bound=0.4,params={period=0.5,length=0.1}}'),
])
@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_law_not_allowed_is_refused_before_anything_runs_nothing_imported(key: str, value: str, command: str,
                                                                            tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    (tmp_path / "tmp_marker_laws.py").write_text(f"from pathlib import Path\nPath({str(marker)!r}).write_text('x')\n"
                                                 + (ROOT / "examples" / "own_laws.py").read_text())
    run = ["--run-id", new_run_id("refused")] if command == "up" else []
    done = _run(ncs_command(command, "scalar", "--set", f"{key}={value}", "--set", "duration=1", *run), tmp_path,
                PYTHONPATH=str(tmp_path))
    line = _one_line(done)
    assert f'{key}.kind = "tmp_marker_laws:' in line and "--allow-plugin tmp_marker_laws" in line, line
    assert "nothing of it was imported" in line and not marker.exists()


@pytest.mark.parametrize("setting, named, rule", [
    ('channel.delay={kind="own_laws:TwoLevel",params={short=0.01,p_slo=0.2}}', "channel.delay.params.p_slo",
     "takes no parameter 'p_slo' (its parameters: short, p_slow)"),
    ('channel.delay={kind="own_laws:TwoLevel",params={p_slow=0.2}}', "channel.delay.params.short",
     "needs this parameter"),
    ('channel.loss={kind="own_laws:Deadline",params={deadline=-1}}', "channel.loss.params.deadline = -1",
     "greater than 0"),
    ('plant.disturbance.params={period=0.1,length=0.5}', "plant.disturbance.params",
     "length = 0.5 s must be at most period = 0.1 s"),
    ('plant.disturbance.kind="uniform"', "plant.disturbance.params",
     'only a plug-in kind ("module:Class") takes params'),
])
def test_a_wrong_parameter_is_one_line_naming_its_key_exit_2(setting: str, named: str, rule: str,
                                                            tmp_path: Path) -> None:
    done = _run(ncs_command("sim", EXAMPLE, "--allow-plugin", MODULE, "--set", setting), tmp_path)
    line = _one_line(done)
    assert named in line and rule in line, line


def _design(**sets: object) -> ncs.Scenario:
    return ncs.with_overrides(ncs.load("scalar"), {"duration": 1.0, **sets})


def test_the_channel_applies_its_laws_in_the_declared_order() -> None:
    """The loss law after the delay law sees the packet's delay; before it, none yet (0 ticks)."""
    seen: list[int] = []

    class Watch(loss.LossLaw):
        def lost(self, packet: object, fate: Fate) -> bool:
            seen.append(fate.delay)
            return False

    for order, expected in ((["delay", "loss"], {9}), (["loss", "delay"], {0})):
        d = design_for(_design(**{"channel.delay": "max", "channel.order": order}))
        applied = [Watch(d, ncs.Params(), loss.law(d).rng) if isinstance(law, loss.LossLaw) else law for law in laws(d)]
        fate = Fate(0)
        for law in applied:
            fate = law.apply(Packet(0, "0", 0.0), fate)
        assert fate == Fate(0, 9, False) and set(seen[-1:]) == expected


def test_a_delay_law_that_gives_no_whole_tick_is_one_line() -> None:
    class Bad(delay.DelayLaw):
        def delay(self, tick: int, packet: object) -> int:
            return 0

    d = design_for(_design())
    with pytest.raises(ncs.ScenarioError, match=r"gave d = 0 .* whole ticks d >= 1"):
        Bad(d, ncs.Params(), delay.law(d).rng).apply(Packet(0, "0", 0.0), Fate(0))


def test_a_disturbance_declares_what_the_promises_rest_on() -> None:
    """known_ahead: the sensor replays w (ncs.roles.promises); the adversary does not let it."""
    from ncs.roles.promises import replay_for

    assert replay_for(design_for(_design(**{"plant.disturbance.kind": "uniform"}))) is not None
    assert replay_for(design_for(_design(**{"plant.disturbance.kind": "adversarial"}))) is None
    assert not disturbance.Adversarial.known_ahead and disturbance.Adversarial.shadows_roles


def test_a_scheme_plugin_takes_its_own_params_and_a_wrong_one_is_one_line(tmp_path: Path) -> None:
    source = (ROOT / "examples" / "own_scheme.py").read_text()
    (tmp_path / "tmp_tuned_scheme.py").write_text(source + '''

class Tuned(SignOnly):
    class Params(ncs.Params):
        margin: float = 1.0

    def design(self, ctx):
        assert self.params.margin == 2.5, self.params
        return super().design(ctx)
''')
    sets = ["--set", 'scheme.kind="tmp_tuned_scheme:Tuned"', "--set", "channel.gamma=0.01", "--set", "duration=1"]
    args = ["sim", "scalar", *sets, "--allow-plugin", "tmp_tuned_scheme", "--json"]
    good = _run(ncs_command(*args, "--set", "scheme.params={margin=2.5}"), tmp_path, PYTHONPATH=str(tmp_path))
    assert good.returncode == 0 and json.loads(good.stdout)["packets"] > 0, good.stderr
    line = _one_line(_run(ncs_command(*args, "--set", "scheme.params={margn=2.5}"), tmp_path, PYTHONPATH=str(tmp_path)))
    assert "scheme.params.margn: tmp_tuned_scheme:Tuned takes no parameter 'margn' (its parameters: margin)" in line


def test_the_role_code_asks_the_registries_no_kind_string_is_compared() -> None:
    """The variation points' kinds are the registries' to know: the roles, the disturbance module and
    the many-loop check compare no kind string (a new kind would otherwise need an edit here too)."""
    import re

    files = ["ncs/roles/channel.py", "ncs/roles/plant.py", "ncs/roles/promises.py", "ncs/plants/disturbance.py",
             "ncs/runtime/local.py"]
    pattern = re.compile(r"(disturbance\.kind|d\.kind|channel\.delay|channel\.loss|\.delay|\.loss)\s*(==|!=|in )")
    found = [f"{f}: {line.strip()}" for f in files for line in (ROOT / f).read_text().splitlines() if pattern.search(line)]
    assert not found, found


SLOWED = '''
from dataclasses import replace
from fractions import Fraction

from pydantic import Field

import ncs
from ncs.network.link import Link, link_bound
from ncs.network.models import link_spec


class Slowed(ncs.NetworkModel):
    """The [network] table's FIFO link at network.capacity / factor."""

    class Params(ncs.Params):
        factor: float = Field(gt=0)

    def _spec(self):
        spec = link_spec(self.net)
        return replace(spec, capacity=spec.capacity / Fraction(self.params.factor))

    def model(self, loops, dt, seed):
        return Link(self._spec(), dt, seed)

    def bound(self, flows, i):
        return link_bound(self._spec(), flows, i)
'''


def test_a_user_network_runs_many_loops_and_one_not_allowed_is_refused(tmp_path: Path) -> None:
    """A network.kind = "module:Class" of the link at capacity / factor: factor 1 is the built-in
    link's run to the digest, factor 20 delays more; not allowed, it is refused before any loop runs."""
    marker = tmp_path / "marker"
    (tmp_path / "tmp_slowed_net.py").write_text(f"from pathlib import Path\nPath({str(marker)!r}).write_text('x')\n"
                                               + SLOWED)
    base = ["sim", "pendulum-8-link", "--json", "--set", "duration=1"]

    def sim(*sets: str) -> dict:
        done = _run(ncs_command(*base, *[a for s in sets for a in ("--set", s)], "--allow-plugin", "tmp_slowed_net"),
                    tmp_path, PYTHONPATH=str(tmp_path))
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    link = sim()
    same = sim('network.kind="tmp_slowed_net:Slowed"', "network.params={factor=1}")
    slow = sim('network.kind="tmp_slowed_net:Slowed"', "network.params={factor=20}")
    assert same["digest"] == link["digest"] and slow["digest"] != link["digest"]
    assert slow["network"]["delay_max"] > link["network"]["delay_max"]
    marker.unlink()
    refused = _run(ncs_command(*base, "--set", 'network.kind="tmp_slowed_net:Slowed"', "--set", "network.params={factor=1}"),
                   tmp_path, PYTHONPATH=str(tmp_path))
    line = _one_line(refused)
    assert 'network.kind = "tmp_slowed_net:Slowed"' in line and "nothing of it was imported" in line and not marker.exists()


def test_a_law_given_as_its_class_is_taken_as_its_module_class_and_allowed(monkeypatch: pytest.MonkeyPatch) -> None:
    """ncs.load takes a disturbance class itself, as it takes a scheme's: its "module:Class", that
    module allowed; a class of another base for the key is refused, nothing allowed."""
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    import own_laws

    sc = ncs.load("scalar", {"duration": 0.5, "plant.disturbance.kind": own_laws.Gust,
                             "plant.disturbance.params.period": 0.2, "plant.disturbance.params.length": 0.05})
    assert sc.plant.disturbance.kind == "own_laws:Gust"
    assert ncs.simulate(sc).summary.ticks == sc.ticks
    with pytest.raises(ncs.ScenarioError, match=r"plant\.disturbance\.kind: TwoLevel is not a subclass of ncs\.DisturbanceLaw"):
        ncs.load("scalar", {"plant.disturbance.kind": own_laws.TwoLevel})


def _read_back(summary: ncs.RunSummary) -> ncs.RunSummary:
    """`summary` through its JSON (the form `ncs sim --json` and `ncs up` hand on) and back."""
    return ncs.RunSummary.from_dict(json.loads(json.dumps(summary.to_dict())))


def test_a_summary_keeps_a_plugin_loss_and_delay_law_typed_through_its_json(monkeypatch: pytest.MonkeyPatch) -> None:
    """A summary holds its channel's laws as their kind and parameters, not as the words it prints:
    a plug-in loss law and delay law read back from JSON as the same typed values."""
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    sc = ncs.load(EXAMPLE, {"duration": 0.5}, plugins=[MODULE])
    summary = ncs.simulate(sc).summary
    assert isinstance(summary.loss, ncs.LossModel) and isinstance(summary.delay, ncs.DelayModel)
    assert summary.loss == ncs.LossModel(sc.channel.loss.kind, sc.channel.loss.params)  # type: ignore[union-attr]
    assert summary.loss.kind == "own_laws:Deadline" and summary.loss.params == {"deadline": 0.04, "p": 0.02}
    assert summary.delay.kind == "own_laws:TwoLevel" and summary.delay.params == {"short": 0.01, "p_slow": 0.2}
    assert summary.to_dict()["loss"] == {"kind": "own_laws:Deadline", "deadline": 0.04, "p": 0.02}
    back = _read_back(summary)
    assert back == summary and type(back.loss) is ncs.LossModel and type(back.delay) is ncs.DelayModel
    # the words only where text is printed: the same as before the laws were typed
    assert str(back.loss) == "own_laws:Deadline {'deadline': 0.04, 'p': 0.02}" and str(back.delay) == "own_laws:TwoLevel"


GILBERT = {"loss": {"kind": "gilbert", "p": 0.1, "r": 0.4, "h": 0.5}, "delay": {"kind": "uniform", "max": 0.3}}


@pytest.mark.parametrize("sets, loss_text, delay_text", [
    (GILBERT, "gilbert p 0.1 r 0.4 k 1 h 0.5 (mean 0.1)", "uniform up to 0.3 s"),
    ({"loss": 0.25, "delay": "max"}, "independent 0.25", "max"),
    ({}, "none", "uniform"),
])
def test_a_summary_keeps_a_built_in_loss_and_delay_law_typed_through_its_json(
        sets: dict[str, object], loss_text: str, delay_text: str) -> None:
    tables = tomllib.loads((ROOT / "scenarios" / "scalar.toml").read_text())
    tables["channel"] |= sets
    summary = ncs.simulate(ncs.load(tables, {"duration": 0.5})).summary
    back = _read_back(summary)
    assert back == summary and type(back.loss) is ncs.LossModel and type(back.delay) is ncs.DelayModel
    if sets is GILBERT:  # the Gilbert-Elliott chain with every parameter, k's default too
        assert back.loss.kind == "gilbert" and back.loss.params == {"p": 0.1, "r": 0.4, "k": 1.0, "h": 0.5}
        assert back.delay.params == {"max": 0.3}
    assert (str(back.loss), str(back.delay)) == (loss_text, delay_text)
