"""Every ``python -m sumo_ridepool ...`` command of README.md and docs/*.md parses with the real
CLI parser, and every option of every command has a help text."""

from __future__ import annotations

import argparse
import re
import shlex
from pathlib import Path

import pytest

from sumo_ridepool.cli import COMMAND_NAMES, build_parser, normalize_argv, parse_args

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PREFIX = "python -m sumo_ridepool"


def _clean(cmd: str) -> list[str]:
    """Tokens after the program name; a synopsis's ``[--opt X]`` brackets are dropped."""
    cmd = re.sub(r"\s+", " ", cmd.replace("\\\n", " ")).strip()
    cmd = cmd.replace("[", "").replace("]", "")
    tokens = shlex.split(cmd, comments=True)
    assert tokens[:3] == ["python", "-m", "sumo_ridepool"], cmd
    return tokens[3:]


def _is_command(text: str) -> bool:
    return re.match(r"python -m sumo_ridepool(\s|$)", text) is not None


def doc_commands() -> list[tuple[str, str]]:
    """(where, command) of every command in a code block line or an inline code span."""
    found: list[tuple[str, str]] = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        blocks = re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S)
        for block in blocks:
            joined = block.replace("\\\n", " ")
            for raw in joined.splitlines():
                line = raw.split("&&")[-1].strip()
                if _is_command(line):
                    found.append((doc.name, line))
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        for span in re.findall(r"`([^`]+)`", prose):
            if _is_command(span):
                found.append((doc.name, span))
    return found


COMMANDS = doc_commands()


def test_docs_name_commands():
    assert len(COMMANDS) >= 15
    used = {(_clean(c) or ["run"])[0] for _, c in COMMANDS}
    # every command is shown somewhere (a scenario path first means 'run')
    assert {"zones", "build", "sweep", "report", "replay", "scenarios", "data",
            "cache"} <= used


@pytest.mark.parametrize(("where", "cmd"), COMMANDS, ids=[f"{w}:{c[:60]}" for w, c in COMMANDS])
def test_doc_command_parses(where, cmd):
    argv = _clean(cmd)
    if "--help" in argv or "-h" in argv:
        with pytest.raises(SystemExit) as exc:
            parse_args(argv)
        assert exc.value.code == 0, f"{where}: `{cmd}`"
        return
    try:
        args = parse_args(argv)
    except SystemExit as exc:  # argparse's usage error
        pytest.fail(f"{where}: `{cmd}` does not parse (exit {exc.code})")
    assert args.command in COMMAND_NAMES
    assert callable(args.runner)


def test_run_is_the_default_command():
    assert parse_args([]).command == "run"
    args = parse_args(["scenarios/x.sumocfg", "--set", "fleet.size=3"])
    assert args.command == "run" and args.scenario == "scenarios/x.sumocfg"
    assert args.overrides == ["fleet.size=3"]
    assert normalize_argv(["zones", "n.net.xml"]) == ["zones", "n.net.xml"]
    args = parse_args(["build", "s.sumocfg", "--force", "-v"])
    assert args.force and args.verbose == 1
    assert parse_args(["--log-level", "warning"]).log_level == "WARNING"


def test_unknown_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        parse_args(["report", "DIR", "--no-such-option"])
    assert exc.value.code == 2
    assert "unrecognized arguments" in capsys.readouterr().err


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_every_option_has_help():
    subs = _subparsers(build_parser())
    assert set(subs) == set(COMMAND_NAMES)
    missing = [
        f"{name} {a.option_strings or a.dest}"
        for name, p in subs.items()
        for a in p._actions
        if not a.help
    ]
    assert missing == []
    for name, p in subs.items():
        text = p.format_help()
        assert "--log-level" in text, name
