"""Damaged recordings: `ncs analyze` over many cut, bit-flipped and rearranged copies of one short run.

Each copy ends in a clean error (exit 2, one line naming the file) or an analysis that either
says it is partial or cut (exit 4), or equals the run's own summary (the flip hit bytes no reading
relies on; exit 0). Never a traceback, never a different result passed off as whole."""

from __future__ import annotations

import json
import random
import signal
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from ncs import scenario
from ncs.cli.main import main
from ncs.errors import INCOMPLETE
from ncs.record import mcap as record
from ncs.record.analysis import analyze
from ncs.runtime.local import simulate
from ncs.scheme import design

from support import PENDULUM, ncs

pytestmark = pytest.mark.timeout(600)
COPIES = 120
PER_COPY_SECONDS = 30  # an alarm, not a timing assertion: a copy that hangs fails the test


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], bytes]:
    sc, text = scenario.load(PENDULUM, ["duration=2"])
    path = tmp_path_factory.mktemp("dmg") / "short.mcap"
    d = design.build(sc)
    with record.Recorder(path, d, text, chunk_seconds=0.25) as rec:
        summary = simulate(d, [rec.observe]).summary
    return summary, path.read_bytes()


def _alarm(signum: int, frame: object) -> None:
    raise TimeoutError(f"ncs analyze took over {PER_COPY_SECONDS} s on one damaged copy")


def _outcome(path: Path, summary: dict[str, Any]) -> str:
    """'error', 'partial' (cut or damaged chunks, said so) or 'whole' (the run's own summary)."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(PER_COPY_SECONDS)
    try:
        done = CliRunner().invoke(main, ["analyze", str(path), "--json", "--allow-violations"])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    if done.exit_code == 2:
        assert isinstance(done.exception, SystemExit), done.exception
        assert str(path.name) in done.output and "Traceback" not in done.output
        return "error"
    assert done.exit_code in (0, INCOMPLETE), (done.exit_code, repr(done.exception), done.output)
    result = json.loads(done.output[:done.output.rindex("}") + 1])  # stderr's last line follows
    f = result["file"]
    assert isinstance(f["partial"], bool) and isinstance(f["complete"], bool) and isinstance(f["cut"], bool)
    if f["partial"] or f["cut"]:
        assert f["note"].startswith(("partial", "file cut")), f["note"]
        assert result["summary"]["ticks"] == f["ticks"] > 0
        assert done.exit_code == INCOMPLETE and not f["complete"]  # never exit 0 on less than the run
        return "partial"
    assert done.exit_code == 0 and f["complete"] and f["end"]["complete"] is True
    # compared as JSON, as printed (histogram keys become strings)
    assert result["summary"] == json.loads(json.dumps(summary)), "a damaged file analyzed as whole must give the run's summary"
    return "whole"


def test_cut_copies_end_in_a_clean_error_or_a_partial_analysis(short_run, tmp_path):
    summary, data = short_run
    rng = random.Random(20261215)
    counts: dict[str, int] = {}
    for i in range(COPIES):
        copy = tmp_path / f"cut-{i}.mcap"
        copy.write_bytes(data[: rng.randrange(0, len(data))])
        outcome = _outcome(copy, summary)
        counts[outcome] = counts.get(outcome, 0) + 1
        copy.unlink()
    print(f"cut copies: {counts}")
    assert "whole" not in counts  # every cut is seen: the end record or the footer is missing
    assert counts.get("error", 0) + counts.get("partial", 0) == COPIES and counts.get("partial", 0) > COPIES // 2


def test_bit_flipped_copies_end_in_a_clean_error_or_a_partial_analysis(short_run, tmp_path):
    summary, data = short_run
    rng = random.Random(1215)
    counts: dict[str, int] = {}
    for i in range(COPIES):
        flipped = bytearray(data)
        at = rng.randrange(len(data))
        flipped[at] ^= 1 << rng.randrange(8)
        copy = tmp_path / f"flip-{i}.mcap"
        copy.write_bytes(bytes(flipped))
        outcome = _outcome(copy, summary)
        counts[outcome] = counts.get(outcome, 0) + 1
        copy.unlink()
    print(f"bit-flipped copies: {counts}")
    assert sum(counts.values()) == COPIES
    # over half the file is compressed chunk data (the rest: metadata, indexes, summary), so
    # many flips are caught as a damaged chunk; the bound is far below the ~60 % seen
    assert counts.get("partial", 0) > COPIES // 4, counts


def test_a_damaged_chunk_is_named_by_time_and_topic_and_the_rest_is_read(short_run, tmp_path):
    summary, data = short_run
    with open(tmp_path / "whole.mcap", "wb") as f:
        f.write(data)
    with open(tmp_path / "whole.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    second = sorted(chunks, key=lambda c: c.chunk_start_offset)[1]
    flipped = bytearray(data)
    flipped[second.chunk_start_offset + second.chunk_length - 10] ^= 0x10  # inside its compressed records
    copy = tmp_path / "flipped.mcap"
    copy.write_bytes(bytes(flipped))
    a = analyze(copy)
    rec = a.recording
    (bad,) = rec.damaged
    assert "/plant/state" in bad["topics"] and bad["t_start"] < bad["t_end"]
    assert rec.partial and not rec.cut and rec.end is not None  # read on to the end record
    assert rec.ticks + rec.ticks_after_damage < summary["ticks"] < rec.ticks + rec.ticks_after_damage + 100
    assert abs(bad["t_start"] - rec.ticks * a.dt) < 1e-9  # replay stops where the damage begins
    # the mcap library still opens the file ncs finished and reads its other chunks
    with open(copy, "rb") as f:
        assert make_reader(f).get_summary() is not None


def _chunks(data: bytes, tmp_path: Path) -> list[tuple[int, int, int]]:
    """(start, end, first tick) of every chunk with the message indexes that follow it, in file order."""
    with open(tmp_path / "whole.mcap", "wb") as f:
        f.write(data)
    with open(tmp_path / "whole.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    run = record.read(tmp_path / "whole.mcap")[0].metadata["ncs.run"]
    start_ns, dt = int(run["start_ns"]), float(run["dt"])
    out = []
    for c in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        end = c.chunk_start_offset + c.chunk_length + c.message_index_length
        out.append((c.chunk_start_offset, end, round((c.message_start_time - start_ns) / 1e9 / dt)))
    return out


@pytest.mark.parametrize("damage", ["duplicated", "swapped", "dropped"])
def test_chunks_rearranged_with_valid_crcs_are_read_up_to_the_damage(short_run, tmp_path, damage):
    """Every chunk in turn: what precedes the damage is replayed, the result says partial, exit 4."""
    _, data = short_run
    chunks = _chunks(data, tmp_path)
    assert len(chunks) >= 6
    for k in range(len(chunks) - 1):
        (a, b, first), (_, d, second) = chunks[k], chunks[k + 1]
        block, after = data[a:b], data[b:d]
        copy = tmp_path / f"{damage}-{k}.mcap"
        if damage == "duplicated":
            copy.write_bytes(data[:b] + block + data[b:])
            replayed = second  # chunk k whole, then its first tick again
        elif damage == "swapped":
            copy.write_bytes(data[:a] + after + block + data[d:])
            replayed = first
        else:
            copy.write_bytes(data[:a] + data[b:])
            replayed = first
        done = CliRunner().invoke(main, ["analyze", str(copy), "--json", "--allow-violations"])
        if replayed == 0:  # the first chunk moved or gone: no whole tick precedes the damage
            assert done.exit_code == 2 and "holds no whole tick" in done.output, (damage, done.output)
            continue
        assert done.exit_code == INCOMPLETE, (damage, k, done.output)
        f = json.loads(done.output[:done.output.rindex("}") + 1])["file"]
        assert f["partial"] is True and f["complete"] is False and f["ticks"] == replayed, (damage, k, f["note"])
        assert f["note"].startswith("partial") and "duplicated, swapped or dropped" in f["note"]
        assert "less than the whole run" in done.output
    # and as a script runs it: the `ncs` command in a process of its own, for the last copy
    script = ncs("analyze", copy, "--json", timeout=60, check=False)
    assert script.returncode == INCOMPLETE and json.loads(script.stdout)["file"]["partial"] is True, script.stderr
