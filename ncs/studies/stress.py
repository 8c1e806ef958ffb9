"""The guarantee search: random admissible designs against the strongest adversaries, every broken guarantee kept.

The paper's guarantees (Lemma lem:uperboundz, eq. eq:jump-upp-suffpart, Lemma le:mine, the rate
bound, t_c - t_s <= gamma) hold for every admissible design, every disturbance |w_j| <= M and
every delay <= gamma. This draws designs at random from one seeded generator: an unstable real
or complex mode, or two channel modes (real and real, or real and complex), in coordinates mixed
by a random similarity transform; M, gamma >= 2 dt, rho0, b, and J from just above the paper's
floor (eq. Sufi!!221's J > M (e^(A gamma) - 1)/(A rho0)) to a few times it. Each runs in-process
against the closed-loop adversarial disturbance and the adversarial channel (and, with `full`,
also against the worst constant disturbance and uniform delays); every check a run's summary
makes is counted per guarantee (the tighter inter-event bound of ncs.scheme.cycle among them),
with the rate over that bound, and a run that breaks one is written out as a scenario file that `ncs sim`
reruns as it ran.

Every number of a draw comes from `random.Random(seed)` through +, -, *, / and ncs.numeric.exact,
so the same seed draws the same designs on every machine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from random import Random
from typing import Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.numeric import exact
from ncs.numeric.ticks import in_ticks
from ncs.runtime.local import simulate
from ncs.scheme import cycle, theory
from ncs.scheme import design as design_module
from ncs.verdict import guarantees
from ncs.verdict.report import counted
from ncs.verdict.summary import RunSummary

FAMILIES = ("real", "complex", "two-mode")
Matrix = list[list[float]]

# the strongest pair: the disturbance that watches the loop and the channel that picks the worst delay
ADVERSARIES: tuple[tuple[str, str], ...] = (("adversarial", "adversarial"),)
# `full` adds the worst constant corner and random delays, which reach other delays and other corners
FULL_ADVERSARIES = (*ADVERSARIES, ("worst", "adversarial"), ("adversarial", "uniform"))


@dataclass(frozen=True)
class Budget:
    designs: int
    cycles: float  # run length in expected trigger cycles (Lemma le:mine's bound + gamma)
    max_ticks: int
    adversaries: tuple[tuple[str, str], ...]


CI = Budget(designs=600, cycles=25, max_ticks=2000, adversaries=ADVERSARIES)
FULL = Budget(designs=3000, cycles=150, max_ticks=20000, adversaries=FULL_ADVERSARIES)


def _log_uniform(rng: Random, lo: float, hi: float) -> float:
    return lo * exact.exp(rng.random() * exact.log(hi / lo))


def _inverse(T: Matrix) -> Matrix:
    """Gauss-Jordan with partial pivoting, in float arithmetic alone (the same bits everywhere)."""
    n = len(T)
    aug = [list(row) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(T)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(aug[r][col]))
        aug[col], aug[pivot] = aug[pivot], aug[col]
        p = aug[col][col]
        aug[col] = [v / p for v in aug[col]]
        for r in range(n):
            if r != col and aug[r][col] != 0:
                f = aug[r][col]
                aug[r] = [v - f * c for v, c in zip(aug[r], aug[col])]
    return [row[n:] for row in aug]


def _matmul(X: Matrix, Y: Matrix) -> Matrix:
    return [[sum(x * Y[k][j] for k, x in enumerate(row)) for j in range(len(Y[0]))] for row in X]


def _mixing(rng: Random, n: int) -> tuple[Matrix, Matrix]:
    """A random similarity transform T (entries in [-1, 1], well conditioned) and its inverse."""
    while True:
        T = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(n)]
        inv = _inverse(T)
        norm = max(sum(abs(v) for v in row) for row in T) * max(sum(abs(v) for v in row) for row in inv)
        if norm < 30:  # keep |row(P^-1)| and the modal M within a few times M
            return T, inv


def _block(modes: list[tuple[float, float]]) -> Matrix:
    """Block-diagonal A: a real eigenvalue a as [a], a complex pair a +- i w as [[a, -w], [w, a]]."""
    n = sum(1 if w == 0 else 2 for _, w in modes)
    A = [[0.0] * n for _ in range(n)]
    i = 0
    for a, w in modes:
        if w == 0:
            A[i][i] = a
            i += 1
        else:
            A[i][i], A[i][i + 1], A[i + 1][i], A[i + 1][i + 1] = a, -w, w, a
            i += 2
    return A


def _modes_for(rng: Random, family: str, gamma: float) -> list[tuple[float, float]]:
    """The block eigenvalues: A gamma from 0.01 to 2, Im(A) gamma from 0.05 to 1.5, a stable one mixed in."""
    def real() -> tuple[float, float]:
        return _log_uniform(rng, 0.01, 2.0) / gamma, 0.0

    def pair() -> tuple[float, float]:
        return _log_uniform(rng, 0.01, 2.0) / gamma, _log_uniform(rng, 0.05, 1.5) / gamma

    if family == "real":
        return [real()] if rng.random() < 0.5 else [real(), (-rng.uniform(0.5, 5), 0.0)]
    if family == "complex":
        return [pair()]
    return [real(), real() if rng.random() < 0.5 else pair()]


def draw(rng: Random, family: str, name: str) -> dict[str, Any]:
    """One random scenario of `family` (before its J and x0 are fitted to its modes): a dict for scenario.from_dict."""
    dt = rng.choice((0.001, 0.002, 0.005))
    gamma = dt * rng.randint(2, 40)
    blocks = _modes_for(rng, family, gamma)
    A0 = _block(blocks)
    n = len(A0)
    T, T_inv = _mixing(rng, n) if n > 1 else ([[1.0]], [[1.0]])
    A = _matmul(_matmul(T, A0), T_inv)
    kappa = max(abs(a) for a, _ in blocks)  # u = -(A + kappa I) x^: A - BK = -kappa I
    K = [[A[i][j] + (kappa if i == j else 0.0) for j in range(n)] for i in range(n)]
    M = 0.0 if rng.random() < 0.05 else _log_uniform(rng, 0.01, 3.0)
    return {
        "name": name, "dt": dt, "seed": rng.randint(1, 10_000),
        "plant": {"A": A, "B": [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)],
                  "x0": [0.0] * n, "xhat0": [0.0] * n, "disturbance": {"kind": "adversarial", "bound": M}},
        "controller": {"K": K},
        "scheme": {"rho0": rng.uniform(0.05, 0.95), "b": 1 + _log_uniform(rng, 1e-4, 1.0), "J": "auto",
                   "J_margin": 1e-9},
        "channel": {"gamma": gamma, "delay": "adversarial"},
    }


def fit(rng: Random, data: dict[str, Any], budget: Budget) -> dict[str, Any]:
    """J from just above each mode's floor, |z(0)| below J, and a run of `budget.cycles` trigger cycles.

    Raises ScenarioError when the draw admits no design (e.g. no phase bits meet eq. loweboundonrho012)."""
    first = design_module.build(scenario.from_dict(data, data["name"]))
    floors = [cm.J_floor for cm in first.channel_modes]
    M = data["plant"]["disturbance"]["bound"]
    # from 1e-3 above the floor (eq. Sufi!!221's strict J > floor, with room for roundoff) to 3 times it
    margin = _log_uniform(rng, 1e-3, 3.0) * min(floors) if M > 0 else _log_uniform(rng, 0.01, 1.0)
    data["scheme"]["J_margin"] = margin
    if any(cm.is_complex for cm in first.channel_modes) and len(first.channel_modes) == 1:
        data["scheme"]["J"] = floors[0] + margin  # the complex rule's J = "auto" lies 8 rho0 times above it
    second = design_module.build(scenario.from_dict(data, data["name"]))
    x0 = [0.0] * len(data["plant"]["x0"])
    for cm in second.channel_modes:  # z_i(0) = c_i, |c_i| < J: x0 = v c (2 Re(v c) for a pair)
        c = complex(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5) if cm.is_complex else 0.0) * cm.J
        x0 = [x + ((2 * v * c).real if cm.is_complex else v.real * c.real) for x, v in zip(x0, cm.vector)]
    data["plant"]["x0"] = x0
    period = max(theory.inter_event_lower(cm.A, cm.J, cm.M, cm.rho0).value for cm in second.channel_modes)
    ticks = min(budget.max_ticks, max(50, in_ticks(budget.cycles * (period + data["channel"]["gamma"]), data["dt"])))
    data["duration"] = ticks * data["dt"]
    return data


def _guarantee(check: Mapping[str, Any]) -> str:
    """The guarantee a check tests, by its row of the table (its `key`): a complex mode's |z(t_c+)| <=
    rho0 J is the real mode's row, the plant's finite state is BOUNDED, and a check of this search's
    own (the rate over the cycle) its rule."""
    if check["key"] == guarantees.DIVERGED.key:
        return BOUNDED
    row = guarantees.by_key(check["key"])
    return check["rule"] if row is None else row.name


@dataclass
class Violation:
    guarantee: str
    detail: str
    family: str
    scenario: dict[str, Any]
    path: Path | None = None


@dataclass
class Report:
    budget: Budget
    seed: int
    designs: dict[str, int] = field(default_factory=dict)  # per family
    rejected: int = 0  # draws that admit no design (redrawn)
    runs: int = 0
    checked: dict[str, int] = field(default_factory=dict)  # guarantee -> times checked
    violations: list[Violation] = field(default_factory=list)

    def count(self, guarantee: str) -> int:
        return sum(1 for v in self.violations if v.guarantee == guarantee)


def run(seed: int = 1, budget: Budget = CI, out: Path | None = None,
        progress: Callable[[int], None] | None = None) -> Report:
    """Draw `budget.designs` designs, run each against `budget.adversaries`, and count every guarantee.

    A broken guarantee is kept with its scenario, written to `out` (when given) as a TOML file."""
    report = Report(budget, seed)
    rng = Random(seed)
    for i in range(budget.designs):
        family = FAMILIES[i % len(FAMILIES)]
        data = _admissible(rng, family, f"stress-{seed}-{i}", budget, report)
        report.designs[family] = report.designs.get(family, 0) + 1
        for kind, delay in budget.adversaries:
            case = {**data, "name": f"{data['name']}-{kind}-{delay}",
                    "plant": {**data["plant"], "disturbance": {**data["plant"]["disturbance"], "kind": kind}},
                    "channel": {**data["channel"], "delay": delay}}
            _run_one(case, family, report, out)
        if progress is not None:
            progress(i + 1)
    return report


def _admissible(rng: Random, family: str, name: str, budget: Budget, report: Report) -> dict[str, Any]:
    while True:
        try:
            return fit(rng, draw(rng, family, name), budget)
        except ScenarioError:
            report.rejected += 1


BOUNDED = "the run completes and x stays finite"
CYCLE_RATE = "R_s <= g over the cycle from t_s (ncs.scheme.cycle)"


def cycle_checks(d: design_module.Design, summary: RunSummary) -> list[dict[str, Any]]:
    """The rate against the tighter inter-event bound of ncs.scheme.cycle, per event-triggered mode
    whose packets carry timing (the run's own checks hold the inter-event time to it, and the rate
    to Lemma le:mine's)."""
    checks = []
    T = summary.duration
    for cm, mode in zip(d.channel_modes, summary.modes):
        tau = cycle.inter_event_from_trigger(cm)
        if not cm.event_triggered or tau.equation != "cycle from t_s":
            continue
        finite = (mode.g_max or cm.g) * (1 / tau.value + 1 / T)
        checks.append({"name": f"mode {cm.mode.index + 1}: {CYCLE_RATE}", "key": "rate_cycle", "rule": CYCLE_RATE,
                       "ok": mode.R_s <= finite,
                       "detail": f"R_s = {mode.R_s:.4g} bit/s, bound over T = {T:g} s: {finite:.4g}"})
    return checks


def _run_one(case: dict[str, Any], family: str, report: Report, out: Path | None) -> None:
    report.runs += 1
    try:
        d = design_module.build(scenario.from_dict(case, case["name"]))
        summary = simulate(d).summary
        # the run's (a skipped one counts nowhere), and the rate over the cycle
        checks = [c.to_dict() for c in summary.checks if not c.skipped] + cycle_checks(d, summary)
        broken = [c for c in checks if not c["ok"]]
    except (ArithmeticError, RuntimeError, ValueError) as exc:  # a run that fails is a finding too, not a crash
        checks, broken = [], [{"name": BOUNDED, "key": guarantees.DIVERGED.key, "ok": False,
                               "detail": f"{type(exc).__name__}: {exc}"}]
    tested = [_guarantee(c) for c in checks]
    for g in tested if BOUNDED in tested else [BOUNDED, *tested]:
        report.checked[g] = report.checked.get(g, 0) + 1
    for b in broken:
        guarantee = _guarantee(b)
        v = Violation(guarantee, b["detail"], family, case)
        if out is not None:
            v.path = save(case, out)
        report.violations.append(v)


def save(case: dict[str, Any], out: Path) -> Path:
    """The scenario as a TOML file `ncs sim` reruns exactly (floats are written to the last bit)."""
    import tomlkit  # lazy: only a run that breaks something writes a file

    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{case['name']}.toml"
    path.write_text(tomlkit.dumps(case))
    return path


def format_report(r: Report) -> str:
    b = r.budget
    fams = ", ".join(f"{n} {f}" for f, n in r.designs.items())
    lines = [f"stress: seed {r.seed}, {sum(r.designs.values())} designs ({fams}; {r.rejected} inadmissible draws "
             f"redrawn), {r.runs} runs of up to {b.max_ticks} ticks against "
             + ", ".join(f"disturbance {k} / delay {d}" for k, d in b.adversaries)]
    width = max(len(g) for g in r.checked) if r.checked else 0
    for g, n in r.checked.items():
        lines.append(f"  {g:<{width}}  {counted(r.count(g), 'violation'):>14} in {counted(n, 'check')}")
    for v in r.violations:
        where = f" -> {v.path}" if v.path is not None else ""
        lines.append(f"VIOLATION {v.guarantee}: {v.detail} ({v.family}, {v.scenario['name']}){where}")
    return "\n".join(lines)
