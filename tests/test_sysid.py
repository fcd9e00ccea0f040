"""System identification of the simulated arm (footnote 1) and ``cosim sysid``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bullet_scene import sysid
from bullet_scene.arm_model import EQ17, DiscreteTF
from controllers.errors import CosimError
from cosim.cli import main


@pytest.fixture(scope="module")
def ident():
    return sysid.identify(seed=3, duration=15.0)


def test_fit_recovers_known_model_offline():
    u = sysid.excitation(600, seed=1)[:, 0]
    y = EQ17.simulate(u)
    m = sysid.fit_model([u], [y], (2, 3))
    assert_allclose(m.num, EQ17.num, rtol=1e-6)
    assert_allclose(m.den, EQ17.den, atol=1e-8)
    noisy = y + np.random.default_rng(0).normal(0, 1e-5, y.shape)  # 10 um noise, 10 mm moves
    m = sysid.fit_model([u], [noisy], (2, 3))
    assert all(sysid.targets_met(m).values())


def test_identified_arm_meets_targets(ident):
    """The issue's must-show: DC gain, dominant pole and step response of the identified A(z)."""
    for fit in (*ident.axes.values(), ident.combined):
        assert abs(fit.model.dc_gain - 1.0) < 0.02
        assert abs(fit.model.dominant_pole - 0.5890) < 0.03
        assert fit.step_nrms < 0.10
        assert fit.fit_nrms < 0.01
    assert ident.ok
    assert ident.cross_coupling < 1e-3


def test_report_and_plant_mapping(ident):
    d = json.loads(json.dumps(ident.to_dict()))
    assert set(d["axes"]) == {"x", "y"}
    assert d["eq17"]["dominant_pole"] == pytest.approx([0.589, 0.0])
    mapping = ident.plant_mapping()
    back = DiscreteTF.from_mapping(json.loads(json.dumps(mapping)))
    assert_allclose(back.num, ident.combined.model.num, rtol=1e-9)
    # the controllers package reads the same file format (cosim design --plant)
    from controllers.plant import arm_from_mapping

    arm = arm_from_mapping(mapping)
    assert_allclose(arm.num, ident.combined.model.num, rtol=1e-9)
    assert_allclose(arm.den, ident.combined.model.den, rtol=1e-9)


def test_other_orders_fit():
    r = sysid.identify(seed=1, duration=8.0, order=(1, 2))
    assert r.combined.model.relative_degree == 1
    assert len(r.combined.model.poles) == 2


def test_halving_physics_step_changes_less_than_1_percent():
    c = sysid.convergence(seed=2, duration=8.0)
    assert c["physics_dt"] == [0.001, 0.0005]
    assert c["ok"]
    assert c["step_change_nrms"] < 0.01 and c["dc_gain_change"] < 0.01


@pytest.mark.parametrize("order", [(3, 3), (0, 0), (-1, 2)])
def test_bad_order(order):
    with pytest.raises(CosimError, match="order"):
        sysid.identify(duration=1.0, order=order)


def test_cli_json_and_plant_file(tmp_path, capsys):
    out = tmp_path / "plant.json"
    assert main(["sysid", "--json", "--duration", "6", "--seed", "4", "--out", str(out)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["plant_file"] == str(out)
    plant = json.loads(out.read_text())
    assert set(plant) >= {"T", "zeros", "poles", "gain"} and plant["T"] == 0.028
    assert not list(tmp_path.glob(".*tmp"))  # atomic write left no temporary file


def test_cli_text_report(capsys):
    assert main(["sysid", "--duration", "4"]) == 0
    text = capsys.readouterr().out
    assert "eq. (17)" in text and "DC gain" in text and "met" in text


def test_cli_bad_input(tmp_path, capsys):
    assert main(["sysid", "--order", "3", "3"]) == 2
    assert "order 3/3" in capsys.readouterr().err
    assert main(["sysid", "--out", str(tmp_path / "missing" / "p.json")]) == 2
    assert main(["sysid", "--duration", "-1"]) == 2


def test_identifies_whatever_the_arm_does():
    """The fit measures the simulated arm, not eq. (17): impose another model, get it back."""
    other = DiscreteTF.from_zpk([], [0.7, 0.3], 0.21, 0.028)  # A(1) = 1, one-sample delay
    r = sysid.identify(seed=5, duration=8.0, order=(0, 2), model=other)
    got = np.sort(r.combined.model.poles.real)
    assert_allclose(got, [0.3, 0.7], atol=1e-3)
    assert not r.ok  # its dominant pole is 0.7, not eq. (17)'s 0.589
