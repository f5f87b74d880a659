"""One rule for options (issue 20): an option that has no effect in the given combination
is refused, and every numeric option refuses what cannot run, in one line with its bound.

Each command declares, next to its parser, when every option has an effect
(:class:`robolearn.cli.Rule`); :func:`robolearn.cli.option_rules` refuses to build a parser
whose table misses an option, so a new option cannot be added without a rule. The tests
here run every declared refusal for real, check that a satisfied rule passes, compare the
outputs of a few pairs, and fuzz every numeric option of every command with the values
that broke the CLI before (2**31, 2**63, 2**64, 10**30, 1e300, -0.0, nan, inf).
"""

from __future__ import annotations

import argparse
import json

import pytest

from robolearn.cli import ALWAYS, build_parser, check_rules, option_name
from tests.adversarial._cases import BASE, _set, leaf_parsers, resolve
from tests.adversarial._harness import assert_refused, run_cli

PARSER = build_parser()
LEAVES = dict(leaf_parsers(PARSER))

#: A valid value for an option given in a rule check (default "1").
VALUE = {"--eps": "1e-3", "--max-iter": "10", "--savgol-window": "7", "--holdout": "0.5",
         "--width": "64", "--height": "64", "--torque-limit": "50", "--animation": "a.gif",
         "--worker-timeout": "5", "--seed": "1", "--method": "vi", "--test": "{COURSE}",
         "--scheduler": "tcp://127.0.0.1:8786", "--discount": "0.9", "--solver": "SCS",
         "--joint-map": "a=b", "--effort": "TorqueSm", "--time-column": "t", "--cv": "3"}


def _rules(command: str) -> dict:
    return LEAVES[command].get_default("_rules")


def _action(command: str, flag: str) -> argparse.Action:
    return next(a for a in LEAVES[command]._actions if option_name(a) == flag)


def _with(argv: list[str], command: str, flag: str, value: str | None = None) -> list[str]:
    action = _action(command, flag)
    if action.nargs == 0:
        return [*argv, flag] if flag not in argv else argv
    if value is None:
        value = VALUE.get(flag, action.choices[0] if action.choices else "1")
    return _set(argv, flag, value)


def _without_rivals(argv: list[str], command: str, flag: str) -> list[str]:
    """``argv`` without the options mutually exclusive with ``flag`` (and their values)."""
    out = list(argv)
    for group in LEAVES[command]._mutually_exclusive_groups:
        names = [option_name(a) for a in group._group_actions]
        if flag in names:
            for rival in names:
                if rival != flag and rival in out:
                    i = out.index(rival)
                    del out[i:i + (1 if _action(command, rival).nargs == 0 else 2)]
    return out


def _violations():
    """``(id, command, argv, flag)`` for every declared rule: the option where it has no effect."""
    out = []
    for command in LEAVES:
        for flag, rule in _rules(command).items():
            if rule.text is not None:
                continue
            base = command.split() + BASE[command]
            for other, values in rule.needs.items():
                if values is None:
                    argv = [a for a in base if a != other]
                else:  # the other option at a value outside the rule's
                    wrong = next(c for c in _action(command, other).choices if c not in values)
                    argv = _with(base, command, other, wrong)
                out.append((f"{command} {flag} without {other}", command, _with(argv, command, flag),
                            flag))
            for other in rule.excludes:
                argv = _with(_with(base, command, other), command, flag)
                out.append((f"{command} {flag} with {other}", command, argv, flag))
    return out


def test_every_command_declares_every_option():
    for command, parser in LEAVES.items():
        rules = _rules(command)
        assert rules, f"{command}: no option table (robolearn.cli.option_rules)"
        names = {option_name(a) for a in parser._actions if a.dest != "help"
                 and "--json" not in a.option_strings and "--quiet" not in a.option_strings}
        assert set(rules) == names, command
        for flag, rule in rules.items():  # the rule is stated in --help
            if rule is not ALWAYS and rule.text is None:
                assert rule.describe() in (_action(command, flag).help or ""), (command, flag)
    assert len(_violations()) >= 20


@pytest.mark.parametrize("case", _violations(), ids=lambda c: c[0])
def test_an_option_without_effect_is_refused(case, tmp_path):
    _, _command, argv, flag = case
    assert_refused(run_cli(resolve(argv, tmp_path), tmp_path), flag, "no effect")


@pytest.mark.parametrize("case", _violations(), ids=lambda c: c[0])
def test_the_same_option_where_it_applies_passes_the_rules(case, tmp_path):
    _, command, _, flag = case
    rule = _rules(command)[flag]
    argv = command.split() + [a for a in BASE[command] if a not in rule.excludes]
    for other, values in rule.needs.items():
        argv = _with(_without_rivals(argv, command, other), command, other,
                     None if values is None else values[0])
    argv = resolve(_with(argv, command, flag), tmp_path)
    args = PARSER.parse_args(argv)
    check_rules(args, argv)  # raises if the rule refused it


@pytest.mark.parametrize("argv,needle", [
    (["simulate", "--model", "spinbot", "--samples", "20", "--out", "d.txt", "--format", "course"],
     "--format"),
    (["spinbot", "identify", "{COURSE}", "--format", "course"], "--format"),
    (["search", "run", "--out", "r", "--epsilon", "0.1"], "epsilon"),
    (["search", "run", "--out", "r", "--sigma-min", "0.1"], "sigma-min"),
    (["reproduce", "--out", "r", "--only", "gridworld", "--profile", "course"], "--profile"),
    (["reproduce", "--out", "r", "--only", "gridworld", "--course-data", "{COURSE}"],
     "--course-data"),
    (["reproduce", "--out", "r", "--only", ""], "--only"),
    (["reproduce", "--out", "r", "--only", " , "], "--only"),
    (["gridworld", "solve", "--hor", "5", "--ep=1e-3"], "--eps"),  # abbreviations count
])
def test_checked_rules_refuse(argv, needle, tmp_path):
    assert_refused(run_cli(resolve(argv, tmp_path), tmp_path), needle)


@pytest.mark.parametrize("argv", [
    ["simulate", "--model", "spinbot", "--samples", "20", "--out", "d.txt", "--coulomb", "0.5"],
    ["spinbot", "simulate", "--samples", "20", "--out", "d.dat"],
])
def test_sticking_keep_into_the_course_layout_is_refused_before_simulating(argv, tmp_path,
                                                                           monkeypatch):
    import robolearn.simulate as simulate_package
    import robolearn.simulate.tracking as tracking
    import robolearn.spinbot.simulate as spinbot_simulate

    def never(*args, **kwargs):
        raise AssertionError("simulated before refusing")

    # Every module that holds a reference to simulate(), so that the patch is undone in each:
    # a module first imported under the patch (spinbot.simulate binds it at import, the lazy
    # package caches it) kept `never` for the later tests.
    for module in (tracking, simulate_package, spinbot_simulate):
        monkeypatch.setattr(module, "simulate", never)
    for given in (["--sticking", "keep"], ["--sticking=keep"]):
        assert_refused(run_cli([*argv, *given], tmp_path), "--sticking", "course layout",
                       "write .npz or .csv")
    for fine in ("drop", "auto"):  # the course layout takes these: no channel is written
        assert "--sticking" not in run_cli([*argv, "--sticking", fine, "--samples", "0"],
                                           tmp_path).err


def _json(argv: list[str], tmp_path, code: int = 0) -> dict:
    o = run_cli([*argv, "--json"], tmp_path)
    assert o.code == code, o.describe()
    return json.loads(o.out)


def test_options_that_apply_change_the_output(tmp_path):
    a = _json(["gridworld", "solve", "--discount", "0.9"], tmp_path)
    b = _json(["gridworld", "solve", "--discount", "0.9", "--eps", "10"], tmp_path)
    c = _json(["gridworld", "solve", "--discount", "0.9", "--max-iter", "3"], tmp_path, code=3)
    assert a["iterations"] > b["iterations"] and c["iterations"] == 3
    w = _json(["spinbot", "simulate", "--samples", "40", "--noise-q", "1e-3",
               "--estimate-derivatives", "--out", "w7.npz", "--savgol-window", "7"], tmp_path)
    x = _json(["spinbot", "simulate", "--samples", "40", "--noise-q", "1e-3",
               "--estimate-derivatives", "--out", "w21.npz"], tmp_path)
    assert w["sha256"] != x["sha256"]
    r = _json(["throw", "reward", "--profile", "physical", "--theta", "900,0,0,0,0,0,0,0,0,0"],
              tmp_path)
    s = _json(["throw", "reward", "--profile", "physical", "--theta", "900,0,0,0,0,0,0,0,0,0",
               "--torque-limit", "1"], tmp_path)
    assert r["reward"] != s["reward"]


# ------------------------------------------------------------------ numeric fuzz

FUZZ = [str(2**31), str(2**63), str(2**64), str(10**30), "1e300", "-0.0", "nan", "inf"]

#: Extra options under which an option has an effect (its rule), for the fuzz.
CONTEXT = {
    ("gridworld solve", "--eps"): ["--discount", "0.9"],
    ("gridworld solve", "--max-iter"): ["--discount", "0.9"],
    ("search run", "--epsilon"): ["--method", "natural"],
    ("search run", "--temperature"): ["--method", "em"],
    ("search run", "--sigma-min"): ["--learn-sigma"],
    ("search run", "--alpha-sigma"): ["--learn-sigma"],
    ("search run", "--worker-timeout"): ["--scheduler", "tcp://127.0.0.1:8786"],
    ("simulate", "--savgol-window"): ["--estimate-derivatives"],
    ("spinbot simulate", "--savgol-window"): ["--estimate-derivatives"],
    ("throw reward", "--torque-limit"): ["--profile", "physical"],
}

#: Values that run and give a checked result (everything else is refused): -0.0 is 0 for
#: every option that takes 0; the search hyper-parameters and the initial distribution
#: may be huge (the run then diverges and says so); a huge accuracy or torque bound only
#: makes the task easier; any seed up to 2**63 - 1 is a seed (an integer option refuses
#: "-0.0").
ACCEPTED = {
    "-0.0": {"--discount", "--mu0", "--noise-q", "--noise-dq", "--noise-ddq", "--noise-u",
             "--viscous", "--coulomb", "identify --holdout", "--g", "--sigma-min"},
    str(2**31): {"--alpha", "--alpha-sigma", "--epsilon", "--temperature", "--mu0", "--sigma0",
                 "--divergence-factor", "--eps", "--torque-limit", "--seed", "--sigma-min"},
}
for _v in (str(2**63), str(2**64), str(10**30), "1e300"):
    ACCEPTED[_v] = ACCEPTED[str(2**31)] - {"--seed"}


def _numeric_cases():
    cases = []
    for command, parser in LEAVES.items():
        if command == "reproduce":  # minutes of work when accepted: its only number is --seed
            continue
        for action in parser._actions:
            name = getattr(action.type, "__name__", "")
            numeric = action.type in (int, float) or name in ("seed_type", "odd_window", "parse", "float",
                                                               "int")
            if not action.option_strings or not numeric:
                continue
            flag = option_name(action)
            context = CONTEXT.get((command, flag), [])
            base = command.split() + BASE[command]
            for c in context:
                if c.startswith("--"):
                    base = _without_rivals(base, command, c)
            base += context
            for value in FUZZ:
                if isinstance(action.nargs, int) and action.nargs > 1:  # --state R C
                    argv = list(base)
                    argv[argv.index(flag) + 1] = value
                else:
                    argv = _set(base, flag, value)
                cases.append(pytest.param(command, flag, value, argv,
                                          id=f"{command} {flag} {value}"))
    return cases


@pytest.mark.parametrize("command,flag,value,argv", _numeric_cases())
def test_numeric_option_fuzz(command, flag, value, argv, tmp_path):
    o = run_cli(resolve(argv, tmp_path), tmp_path, timeout=30)
    accepted = ACCEPTED.get(value, set())
    if flag in accepted or f"{command} {flag}" in accepted:
        assert o.code in (0, 3), o.describe()  # 3: a flagged, unconverged result
        assert "Traceback" not in o.err and "internal error" not in o.err, o.describe()
    else:
        assert_refused(o, flag.lstrip("-").replace("-", "_")
                       if flag.lstrip("-").replace("-", "_") in o.err else flag)


def test_reproduce_seed_bound(tmp_path):
    for value in (str(2**63), str(2**64), str(10**30), "1e300", "nan", "inf"):
        assert_refused(run_cli(["reproduce", "--out", "r", "--seed", value], tmp_path), "--seed")
