"""The grounded defaults (issue 13): the world-dependent roller friction and the JR3-style sensor."""

from __future__ import annotations

import argparse

import pytest
from _cli_support import refused

from bullet_scene.roller_friction import PUBLISHED
from cosim.commands.run import add_run_options, config_from_args
from cosim.config import RunConfig, default_roller_friction
from cosim.plant_fmu.variables import WORLD_DEFAULT, config_parameters
from cosim.sweep import SweepCase


def _args(*argv: str) -> RunConfig:
    p = argparse.ArgumentParser()
    add_run_options(p)
    return config_from_args(p.parse_args(list(argv)))


def test_roller_friction_default_follows_the_world() -> None:
    assert RunConfig().roller_friction == PUBLISHED.coefficient == pytest.approx(0.0019)
    assert RunConfig(world="model").roller_friction == 0.0
    assert RunConfig(friction=0.1).roller_friction == 0.0  # a sliding roller does not also roll
    assert default_roller_friction("bullet") == PUBLISHED.coefficient
    # the study derives its model-world cases from a pybullet base: the default follows
    assert RunConfig().with_(world="model").roller_friction == 0.0
    assert RunConfig(world="model").with_(world="bullet").roller_friction == PUBLISHED.coefficient
    assert RunConfig().with_(friction=0.2).roller_friction == 0.0
    # an explicit value is kept
    assert RunConfig(roller_friction=0.0).with_(contour="step").roller_friction == 0.0
    assert RunConfig(roller_friction=0.0).with_(world="model").roller_friction == 0.0


def test_roller_friction_on_the_command_line() -> None:
    assert _args().roller_friction == PUBLISHED.coefficient
    assert _args("--world", "model").roller_friction == 0.0  # runs as before the switch
    assert _args("--roller-friction", "0").roller_friction == 0.0
    assert _args("--roller-friction", "0.01").roller_friction == 0.01


def test_explicit_roller_friction_in_the_model_world_is_refused(capsys) -> None:
    refused(capsys, ["run", "--world", "model", "--roller-friction", "0.0019", "--out", "x.csv"],
            "--roller-friction 0.0019", "frictionless by definition", "--world bullet")


def test_the_plant_fmu_leaves_the_default_to_the_world() -> None:
    generic = {p.name: p for p in config_parameters()}["roller_friction"]
    assert generic.start == WORLD_DEFAULT < 0 and not generic.optional
    for world, value in (("bullet", PUBLISHED.coefficient), ("model", 0.0)):
        run = {p.name: p for p in config_parameters(RunConfig(world=world))}["roller_friction"]
        assert run.start == value  # a run's export writes the value it ran with


def test_the_default_sensor_is_the_jr3_model() -> None:
    cfg = RunConfig()
    assert (cfg.noise_model, cfg.sensor_filter, cfg.sensor_noise_counts) == ("jr3", 3, 1.0)
    assert _args().noise_model == "jr3"
    white = _args("--noise-model", "white", "--noise", "0.3")
    assert (white.noise_model, white.noise) == ("white", 0.3)
    assert _args("--noise-model", "white").noise == 0.2  # the white model keeps its level
    label = SweepCase(cfg).label
    assert label["noise_model"] == "jr3" and label["noise_N"] is None
    assert SweepCase(white).label["noise_N"] == 0.3


def test_a_white_noise_level_with_the_jr3_model_is_refused(capsys) -> None:
    refused(capsys, ["run", "--noise", "0.2", "--out", "x.csv"], "--noise 0.2", "--noise-model white")
    refused(capsys, ["sweep", "--noises", "0.1,0.2"], "--noises", "--noise-model white")


def test_a_white_noise_level_given_to_a_jr3_config_is_refused_not_ignored() -> None:
    from controllers.errors import CosimError

    assert RunConfig().noise is None and RunConfig().white_noise == 0.0
    assert RunConfig(noise_model="white").noise == RunConfig(noise_model="white").white_noise == 0.2
    for level in (0.0, 0.2, 0.5):  # the default level too: under jr3 no level is used
        with pytest.raises(CosimError, match=r"white noise model's level.*noise_model='white'"):
            RunConfig(noise=level)
    with pytest.raises(CosimError, match="noise must be finite"):  # the value's own check first
        RunConfig(noise=float("nan"))
    # a change of model takes the default level along, an explicit one is not dropped silently
    assert RunConfig().with_(noise_model="white").noise == 0.2
    assert RunConfig(noise_model="white").with_(noise_model="jr3").noise is None
    with pytest.raises(CosimError, match="white noise model's level"):
        RunConfig(noise_model="white", noise=0.5).with_(noise_model="jr3")


def test_the_plant_fmu_leaves_the_noise_level_to_the_model() -> None:
    generic = {p.name: p for p in config_parameters()}["noise"]
    assert generic.start == WORLD_DEFAULT < 0 and not generic.optional
    jr3 = {p.name: p for p in config_parameters(RunConfig())}["noise"]
    assert jr3.start == WORLD_DEFAULT  # unset under jr3: not 0, which would be refused
    white = {p.name: p for p in config_parameters(RunConfig(noise_model="white", noise=0.3))}
    assert white["noise"].start == 0.3
