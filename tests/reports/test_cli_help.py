"""The command line's help: every option says what it does, and names its value."""

from __future__ import annotations

import argparse
import json

import pytest

from slumplab._version import __version__
from slumplab.reports.cli import build_parser, main


def _parsers(parser, path=None):
    """``(path, parser)`` for the parser and every subcommand parser below it."""
    path = path or (parser.prog,)
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, path + (name,))


def help_problems(parser) -> list[str]:
    """What a reader of ``--help`` would miss: options without help text, and options that
    take a value but show argparse's made-up metavar (the dest in capitals)."""
    out = []
    for path, p in _parsers(parser):
        for a in p._actions:
            if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            name = "/".join(a.option_strings) or a.dest
            where = " ".join(path) + " " + name
            if not a.help or a.help == argparse.SUPPRESS:
                out.append(f"{where}: no help text")
            takes_value = a.nargs != 0
            if takes_value and a.metavar is None and a.choices is None:
                out.append(f"{where}: no metavar (argparse shows {a.dest.upper()!r})")
            if a.help and "%%" in a.help % {"prog": p.prog, "default": a.default,
                                            "choices": a.choices, "metavar": a.metavar,
                                            "dest": a.dest}:
                out.append(f"{where}: '%%' in its help")
        if p.description and "%%" in p.description:
            out.append(f"{' '.join(path)}: '%%' in its description")
    return out


def test_every_option_of_every_command_has_help_and_a_metavar():
    assert help_problems(build_parser()) == []


def test_the_checker_catches_a_bare_option():
    bad = argparse.ArgumentParser(prog="x", description="95 %% intervals")
    sub = bad.add_subparsers(dest="command", metavar="COMMAND")
    s = sub.add_parser("simulate", help="one run")
    s.add_argument("--bulk-density", dest="bulk_density")            # no help, no metavar
    s.add_argument("--friction", choices=("coulomb", "mu_i"))        # choices, no help
    s.add_argument("--json", action="store_true", help="print JSON")  # a flag: fine
    got = help_problems(bad)
    assert "x simulate --bulk-density: no help text" in got
    assert "x simulate --bulk-density: no metavar (argparse shows 'BULK_DENSITY')" in got
    assert "x simulate --friction: no help text" in got
    assert "x: '%%' in its description" in got
    assert not any("--json" in g for g in got)


def test_help_texts_render_without_a_doubled_percent(capsys):
    for cmd in (["calibrate"], ["study", "cost"], ["validate"], ["simulate"]):
        with pytest.raises(SystemExit):
            main([*cmd, "--help"])
        text = capsys.readouterr().out
        assert "%%" not in text, cmd
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    assert "95 % intervals" in capsys.readouterr().out


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"slumplab {__version__}"


GRID = ["--nx", "100", "--ny", "60"]


def test_mu_i_is_the_friction_spelling_and_mui_an_alias(capsys):
    runs = {}
    for spelling in ("mu_i", "mui", "MU_I"):
        assert main(["simulate", "--resolution", "20mm", *GRID, "--friction", spelling,
                     "--json"]) == 0
        runs[spelling] = json.loads(capsys.readouterr().out)
    assert runs["mu_i"]["x_d_m"] == runs["mui"]["x_d_m"] == runs["MU_I"]["x_d_m"]
    assert "delta_s" in runs["mu_i"]["defaults_used"]      # the mu(I) angles were used
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--friction", "mu-i"])
    assert exc.value.code == 2
    assert "invalid choice: 'mu-i'" in capsys.readouterr().err


def test_resolution_is_the_cell_size_and_dx_its_alias(capsys):
    outs = []
    for args in (["--resolution", "20mm"], ["--dx", "20mm"], ["--resolution", "20 mm", *GRID]):
        assert main(["simulate", *args, "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    # 20 mm cells over the paper's 2 m x 1.2 m plane: 100 x 60, as given explicitly
    assert outs[0]["x_d_m"] == outs[1]["x_d_m"] == outs[2]["x_d_m"]
    assert outs[0]["cell_updates"] == outs[2]["cell_updates"]
    assert main(["simulate", "--resolution", "quick", "--nx", "3", "--ny", "1",
                 "--release-x", "0.5m"]) == 2       # explicit --nx/--ny win over the plane
    assert "--release-x" in capsys.readouterr().err


def test_calibrate_takes_mu_i_and_the_old_mui():
    parser = build_parser()
    for spelling in ("mu_i", "mui"):
        args = parser.parse_args(["calibrate", "--experiments", "x", "--friction", spelling])
        assert args.friction == "mu_i"
