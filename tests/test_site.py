"""The reference site builds with every warning an error: `mkdocs build --strict` (mkdocs.yml), the
pages of docs/ and the API reference mkdocstrings generates from the docstrings of `ncs.__all__`.

A broken link or anchor, a page left out of the nav, or a docstring mkdocstrings cannot read fails
the build. Nothing is installed here: mkdocs, mkdocs-material and mkdocstrings come with the
`test` extra (through `docs`).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import ncs

from support import ROOT

pytestmark = pytest.mark.timeout(240)
# mkdocs-material prints a banner about MkDocs 2.0 unless told not to; it is no warning of this site's
QUIET = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}


def _build(config: Path, site: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(config),
                           "--site-dir", str(site)], check=False, capture_output=True, text=True, env=QUIET,
                           timeout=200)


def test_the_site_builds_strict_with_every_public_name(tmp_path):
    done = _build(ROOT / "mkdocs.yml", tmp_path / "site")
    log = done.stdout + done.stderr
    warnings = [line for line in log.splitlines() if "WARNING" in line or "ERROR" in line]
    assert done.returncode == 0 and not warnings, f"mkdocs build --strict exited {done.returncode}:\n{log[-4000:]}"
    reference = (tmp_path / "site" / "reference" / "index.html").read_text()
    shown = set(re.findall(r'id="ncs\.(\w+)"', reference))
    missing = [name for name in ncs.__all__ if not name.startswith("_") and name not in shown]
    assert not missing, f"the API reference (docs/reference.md) leaves out {missing}"


def test_a_broken_link_or_anchor_fails_the_build(tmp_path):
    """The validation of mkdocs.yml, on a page of its own (no API reference: a small build): a link
    to a missing page and one to a missing heading each fail it."""
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    config["plugins"] = ["search"]
    for page, link in {"missing-page": "gone.md", "missing-anchor": "#no-such-heading"}.items():
        docs = tmp_path / page / "docs"
        docs.mkdir(parents=True)
        (docs / "index.md").write_text(f"# A page\n\n[gone]({link})\n")
        config |= {"docs_dir": str(docs), "nav": [{"Home": "index.md"}]}
        (tmp_path / page / "mkdocs.yml").write_text(yaml.safe_dump(config))
        done = _build(tmp_path / page / "mkdocs.yml", tmp_path / page / "site")
        assert done.returncode != 0, f"{page}: the strict build passed:\n{done.stdout}{done.stderr}"
        assert f"link '{link}'" in done.stdout + done.stderr, f"{page}: the build's error does not name {link}"
