"""The command line the Python results are compared with: the `rotor`
binary of this workspace (``ROTOR_CLI`` names another), run with the same
arguments; its JSON and CSV outputs are read back exactly (shortest
round-trip numbers)."""

from __future__ import annotations

import csv
import io
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
MODELS = ROOT / "models"


def _cli_path() -> str:
    given = os.environ.get("ROTOR_CLI")
    if given:
        return given
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "rotor"
        if p.exists():
            return str(p)
    pytest.exit("no rotor binary: build it (cargo build) or set ROTOR_CLI", returncode=2)


CLI = _cli_path()


class Cli:
    """Runs the command line."""

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run([CLI, *args], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"rotor {' '.join(args)} failed: {p.stderr}")
        return p

    def json(self, *args: str) -> dict:
        return json.loads(self.run(*args, "--json").stdout)

    def error(self, *args: str) -> str:
        """The message of a failing run (stderr, without `error: `)."""
        p = self.run(*args, check=False)
        assert p.returncode != 0, f"rotor {' '.join(args)} succeeded"
        msg = p.stderr.strip()
        return msg[len("error: "):] if msg.startswith("error: ") else msg

    def csv(self, path: pathlib.Path) -> dict[str, list[str]]:
        text = "".join(l for l in path.read_text().splitlines(True) if not l.startswith("#"))
        rows = list(csv.reader(io.StringIO(text)))
        return {h: [r[k] for r in rows[1:]] for k, h in enumerate(rows[0])}


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli()


def num(s: str) -> float:
    return float(s) if s != "" else float("nan")
