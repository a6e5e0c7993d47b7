"""The command line's shared option groups (``controller/commands/options.py``): bad values name the
option, left-out options keep the library's defaults, the help quotes the library's defaults, and
building the parser loads none of the heavy libraries."""

from __future__ import annotations

import argparse
import inspect
import json
import math
import subprocess
import sys

import pytest
from wary.controller.base.errors import InputError
from wary.controller.cli import COMMAND_MODULES, COMMAND_NAMES, build_parser, main
from wary.controller.commands import options


def parser_with(*adders) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="t", exit_on_error=False)
    for add in adders:
        add(p)
    return p


def help_of(parser: argparse.ArgumentParser, flag: str) -> str:
    """The help text of one option, as ``--help`` prints it (``%(default)s`` expanded)."""
    action = next(a for a in parser._actions if flag in a.option_strings)
    return argparse.HelpFormatter("t")._expand_help(action)


def sub_parser(command: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]


# ---------------------------------------------------------------------------- bad values name the option


@pytest.mark.parametrize(("argv", "option"), [
    (["--arm", "PSM*"], "--arm"),
    (["--arm", ""], "--arm"),
    (["--namespace", "a b"], "--namespace"),
])
def test_a_bad_arm_or_namespace_names_the_option(argv, option):
    args = parser_with(options.add_arm_options).parse_args(argv)
    with pytest.raises(InputError, match=rf"^{option}: ") as err:
        options.arm_from_args(args)
    assert err.value.field == option


def test_the_arm_options_give_the_arm_and_namespace_with_the_wire_default():
    p = parser_with(options.add_arm_options)
    assert options.arm_from_args(p.parse_args([])) == ("PSM1", None)
    assert options.arm_from_args(p.parse_args(["--arm", "PSM2", "--namespace", "/lab"])) == ("PSM2", "/lab")


def test_a_plane_origin_must_be_finite():
    p = parser_with(lambda q: options.add_plane_origin_option(q, "a 2-D scene's", from_scene=True))
    assert options.plane_origin_from_args(p.parse_args([])) is None
    assert options.plane_origin_from_args(p.parse_args(["--plane-origin", "0", "0.1", "-0.2"])) == (0.0, 0.1, -0.2)
    for bad in ("nan", "inf"):
        with pytest.raises(InputError, match=r"^--plane-origin: expected three finite coordinates"):
            options.plane_origin_from_args(p.parse_args(["--plane-origin", "0", bad, "0"]))


def test_the_plane_origin_help_quotes_the_library_default():
    from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN
    from wary.controller.service.settings import ServiceSettings

    shown = " ".join(f"{v:g}" for v in DEFAULT_PLANE_ORIGIN)
    assert ServiceSettings().plane_origin == DEFAULT_PLANE_ORIGIN
    for command in ("run", "sim", "record"):
        assert shown in help_of(sub_parser(command), "--plane-origin"), command


@pytest.mark.parametrize("value", ["0", "-1", "nan"])
def test_durations_and_timeouts_must_be_positive(value):
    p = parser_with(lambda q: options.add_duration_option(q, "stop"), lambda q: options.add_timeout_option(q, 5, "x"))
    with pytest.raises(InputError, match=r"^--duration: expected a positive number of seconds"):
        options.duration_from_args(p.parse_args(["--duration", value]))
    with pytest.raises(InputError, match=r"^--timeout: expected a positive number of seconds"):
        options.timeout_from_args(p.parse_args(["--timeout", value]))
    ok = p.parse_args([])
    assert options.duration_from_args(ok) is None and options.timeout_from_args(ok) == 5


def test_a_target_must_be_finite():
    p = parser_with(lambda q: options.add_target_arguments(q, "goal"))
    assert options.target_from_args(p.parse_args(["0.01", "0", "-0.1"])) == [0.01, 0.0, -0.1]
    with pytest.raises(InputError, match=r"^X Y Z: expected three finite coordinates"):
        options.target_from_args(p.parse_args(["0", "inf", "0"]))


def test_from_args_leaves_out_what_was_not_given_and_names_the_flag_of_a_bad_field():
    def make(**kw):
        if kw.get("rate", 1) <= 0:
            raise InputError("must be positive", field="rate.value")
        return kw

    args = argparse.Namespace(rate=None, max_iter=3)
    flags = {"rate": "--rate", "max_iter": "--max-iter"}
    assert options.from_args(make, args, flags) == {"max_iter": 3}
    assert options.from_args(make, args, flags, max_iter=None, extra=()) == {"extra": ()}
    with pytest.raises(InputError, match=r"^--rate: must be positive"):
        options.from_args(make, argparse.Namespace(rate=-1.0), {"rate": "--rate"})


def test_network_where_names_the_endpoints_or_the_file():
    p = parser_with(options.add_network_options)
    assert options.network_where(p.parse_args(["-e", "tcp/a:1", "--connect", "tcp/b:2"])) == "tcp/a:1, tcp/b:2"
    assert options.network_where(p.parse_args(["--config", "x.json5"])) == "the configuration file"
    assert options.network_where(p.parse_args([])) == "Zenoh defaults"


@pytest.mark.parametrize(("argv", "option"), [
    (["goal", "0", "0", "-0.1", "--timeout", "0"], "--timeout"),
    (["status", "--timeout", "-1"], "--timeout"),
    (["move", "0", "0", "-0.1", "--tolerance", "0"], "--tolerance"),
    (["move", "0", "0", "-0.1", "--arm", "PSM/*"], "--arm"),
    (["record", "-o", "demos", "--wait", "0"], "--wait"),
    (["record", "-o", "demos", "--duration", "0"], "--duration"),
    (["record", "-o", "demos", "--plane-origin", "0", "nan", "0"], "--plane-origin"),
    (["run", "--model", "m", "--duration", "-2"], "--duration"),
    (["run", "--model", "m", "--namespace", "a b"], "--namespace"),
    (["sim", "--plane-origin", "nan", "0", "0"], "--plane-origin"),
    (["sim", "--duration", "0"], "--duration"),
])
def test_commands_refuse_bad_shared_options_naming_them_before_any_work(tmp_path, monkeypatch, capsys, argv, option):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"wary {argv[0]}: error: {option}: " in err, err
    assert not (tmp_path / "demos").exists()  # nothing was written


# ---------------------------------------------------------------------------- wary learn: LearnOptions


def test_learn_without_options_learns_with_learn_options_defaults(tmp_path):
    from wary.controller.commands.learn import learn_options_from_args
    from wary.controller.learning.options import LearnOptions

    args = build_parser().parse_args(["learn", str(tmp_path), "-o", str(tmp_path / "m")])
    assert learn_options_from_args(args) == LearnOptions()
    args = build_parser().parse_args(["learn", str(tmp_path), "-o", "m", "--dt", "0.01", "--vel-limit", "0.1",
                                      "--attract", "crumb", "--learn-q", "--skill", "dsgmr"])
    assert learn_options_from_args(args) == LearnOptions(dt=0.01, vel=0.1, attract=("crumb",), learn_q=True,
                                                         skill="dsgmr")
    args = build_parser().parse_args(["learn", str(tmp_path), "-o", "m", "--repel-all"])
    assert learn_options_from_args(args).attract == ()


@pytest.mark.parametrize(("argv", "option"), [
    (["--dt", "0"], "--dt"), (["--horizon", "1"], "--horizon"), (["--vel-limit", "-1"], "--vel-limit"),
    (["--acc-limit", "nan"], "--acc-limit"), (["--attract", "cat", "--repel-all"], "--attract"),
])
def test_bad_learn_options_name_the_option(tmp_path, argv, option):
    from wary.controller.commands.learn import learn_options_from_args

    args = build_parser().parse_args(["learn", str(tmp_path), "-o", "m", *argv])
    with pytest.raises(InputError, match=rf"^{option}: "):
        learn_options_from_args(args)


def test_learn_options_refuse_bad_values_naming_the_field():
    from wary.controller.learning.options import LearnOptions

    for field, value in (("skill", "gmm"), ("denoise", "pca"), ("tol", 0.0), ("max_iter", 0), ("restarts", -1),
                         ("workspace_margin", -0.1), ("q", math.inf)):
        with pytest.raises(InputError, match=rf"^{field}: "):
            LearnOptions(**{field: value})


def test_learn_help_and_model_files_share_the_learn_options_defaults():
    from wary.controller.learning.options import LearnOptions
    from wary.controller.model.files import ControllerFile

    c, d = ControllerFile(), LearnOptions()
    assert (c.dt, c.horizon, c.max_iter, c.tol) == (d.dt, d.horizon, d.max_iter, d.tol)
    p = sub_parser("learn")
    for flag, value in (("--dt", d.dt), ("--horizon", d.horizon), ("--vel-limit", d.vel), ("--acc-limit", d.acc),
                        ("--skill", d.skill), ("--denoise", d.denoise), ("--seed", d.seed)):
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        assert f"default {shown}" in help_of(p, flag), flag


# ---------------------------------------------------------------------------- the help quotes the library


def test_run_help_quotes_service_settings_and_leaves_them_to_it(tmp_path):
    from wary.controller.commands.run import FLAGS, settings_from_args
    from wary.controller.service.settings import ServiceSettings

    s = ServiceSettings()
    p = sub_parser("run")
    for field in ("rate", "servo_lag", "max_servo_lag", "filter_time", "stale_after", "goal_tolerance",
                  "collision_window", "obstacles_key", "arm", "plan_rate"):
        value = getattr(s, field)
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        assert f"default {shown}" in help_of(p, FLAGS[field]), field
    assert settings_from_args(build_parser().parse_args(["run", "--model", str(tmp_path)])) == s


def test_view_help_quotes_view_settings():
    from wary.controller.view.node import ViewSettings

    s, p = ViewSettings(), sub_parser("view")
    assert f"default {s.rate:g}" in help_of(p, "--rate")
    assert f"default {s.trail_seconds:g}" in help_of(p, "--trail")
    assert f"default {s.port}" in help_of(p, "--port") and f"default {s.host}" in help_of(p, "--host")
    assert f"default {s.obstacles_key}" in help_of(p, "--obstacles-key")


def test_sim_help_quotes_sim_config():
    from wary.sim.node import SimConfig

    p = sub_parser("sim")
    assert f"default {SimConfig.rate:g}" in help_of(p, "--rate")
    assert f"default {SimConfig.arm}" in help_of(p, "--arm")


def test_demo_help_quotes_demo_options():
    from wary.controller.tasks.demo import DemoOptions

    d, p = DemoOptions(), sub_parser("demo")
    assert f"default {d.output}" in help_of(p, "--output")
    assert f"default {d.demos.relative_to(d.demos.parents[2])}" in help_of(p, "--demos")
    assert f"default {d.scene.relative_to(d.demos.parents[2])}" in help_of(p, "--scene")


def test_operator_help_quotes_the_client_defaults():
    from wary.controller.client.controller import ControllerClient
    from wary.controller.wire.certs import make_dev_certs

    tolerance = inspect.signature(ControllerClient.move_to).parameters["tolerance"].default
    assert help_of(sub_parser("move"), "--tolerance").endswith(f"(default {tolerance:g})")
    arm = inspect.signature(ControllerClient).parameters["arm"].default
    for command in ("move", "goal", "status", "record"):
        assert f"default {arm}" in help_of(sub_parser(command), "--arm"), command
    days = inspect.signature(make_dev_certs).parameters["days"].default
    assert help_of(sub_parser("certs"), "--days") == f"validity in days (default {days})"


# ---------------------------------------------------------------------------- the import rule


HEAVY = ("numpy", "pydantic", "yaml", "numba", "zenoh", "pybullet", "rich", "matplotlib", "cryptography", "scipy")


def test_building_every_command_parser_loads_no_heavy_library():
    code = (
        "import argparse, importlib, json, sys\n"
        "from wary.controller.cli import COMMAND_MODULES\n"
        "sub = argparse.ArgumentParser().add_subparsers()\n"
        "for name in COMMAND_MODULES:\n"
        "    importlib.import_module(f'wary.controller.commands.{name}').add_parser(sub)\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    loaded = set(json.loads(out.stdout))
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_every_command_module_has_the_same_shape(name):
    import importlib

    module = importlib.import_module(f"wary.controller.commands.{name}")
    assert list(inspect.signature(module.add_parser).parameters) == ["sub"]
    assert list(inspect.signature(module.run).parameters) == ["args"]
    assert "options.add_command(sub, " in inspect.getsource(module.add_parser)
    assert (module.__doc__ or "").startswith("``wary "), "the docstring starts with the command line"
    assert module.add_parser.__doc__ == f"Register ``wary {COMMAND_NAMES.get(name, name)}``."


def test_a_command_description_prints_as_one_wrapped_paragraph():
    text = sub_parser("sim").format_help()
    description = text.split("\n\n")[1]
    assert description.startswith("Run the simulated da Vinci PSM: PyBullet physics at 1 kHz, serving the same")
    assert all(line and not line[0].isspace() for line in description.splitlines()), description
    assert "{" not in description and '"""' not in description
