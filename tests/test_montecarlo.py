"""``evaluate --monte-carlo``: the drawn rigs follow their stated distributions, are
reproducible, the spreads file is checked, and the command writes the summary, JSON and
figure; the same numbers from every engine (slow)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _fleetdata import run_main

from frictionnet._dask import SYNCHRONOUS
from frictionnet.errors import InputError, ParameterError
from frictionnet.estimators import TABLE1
from frictionnet.evaluation import (
    MonteCarloSpreads,
    draw_rigs,
    read_spreads,
    run_monte_carlo,
)
from frictionnet.rig import paper_rig


def test_draws_follow_the_stated_distributions():
    centre = paper_rig().replace(delay_samples=1)
    rigs, drawn = draw_rigs(centre, 4000, seed=3)
    c = centre.cylinder
    lm = np.log([r.cylinder.mass_kg / c.mass_kg for r in rigs])
    lb = np.log([r.cylinder.bulk_modulus_Pa / c.bulk_modulus_Pa for r in rigs])
    lk = np.log([r.cylinder.valve_gain / c.valve_gain for r in rigs])
    lf = np.log([r.friction.coulomb_N / centre.friction.coulomb_N for r in rigs])
    # the standard error of a standard deviation from 4000 draws is 1.1 %
    for x, s in ((lm, 0.10), (lb, 0.20), (lk, 0.10), (lf, 0.20)):
        assert abs(np.mean(x)) < 4 * s / math.sqrt(4000)
        assert np.std(x) == pytest.approx(s, rel=0.05)
    # Coulomb and breakaway levels move together, viscous on its own
    ls = np.log([r.friction.static_N / centre.friction.static_N for r in rigs])
    np.testing.assert_allclose(ls, lf, atol=1e-12)
    lv = np.log([r.friction.sigma2_N_s_per_m / centre.friction.sigma2_N_s_per_m
                 for r in rigs])
    assert abs(np.corrcoef(lv, lf)[0, 1]) < 0.06
    ce = np.array([r.valve.ce_V for r in rigs])
    assert np.std(ce) == pytest.approx(0.10, rel=0.05) and (ce <= 0).all()
    delay = np.array([r.delay_samples for r in rigs])
    assert set(delay) == {1, 2} and np.mean(delay == 2) == pytest.approx(0.1, abs=0.015)
    # the controller keeps believing the centre rig
    assert all(r.believed_cylinder == c and r.believed_valve == centre.valve for r in rigs)
    assert drawn[7]["mass_kg"] == rigs[7].cylinder.mass_kg


def test_draws_are_reproducible_and_spreads_can_be_turned_off():
    a, _ = draw_rigs(paper_rig(), 5, seed=1)
    b, _ = draw_rigs(paper_rig(), 5, seed=1)
    c, _ = draw_rigs(paper_rig(), 5, seed=2)
    assert a == b and a != c
    none = MonteCarloSpreads(mass_rel_std=0, bulk_modulus_rel_std=0, valve_gain_rel_std=0,
                             friction_rel_std=0, viscous_rel_std=0, deadzone_std_V=0,
                             delay_samples=(0,), delay_weights=(1,))
    rigs, _ = draw_rigs(paper_rig(), 3, none, seed=0)
    assert all(r.cylinder == paper_rig().cylinder and r.friction == paper_rig().friction
               for r in rigs)


def test_spreads_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[spreads]\nmass_rel_std = 0.05\ndelay_samples = [0, 1, 2]\n"
                 "delay_weights = [2, 1, 1]\n")
    s = read_spreads(p)
    assert s.mass_rel_std == 0.05 and s.delay_weights == (0.5, 0.25, 0.25)
    assert s.friction_rel_std == MonteCarloSpreads().friction_rel_std
    for text, what in (("[spreads]\nmass = 0.1\n", "spreads.mass: unknown key"),
                       ("[spreads]\nmass_rel_std = -1\n", "spreads.mass_rel_std"),
                       ("[spreads]\ndelay_samples = [0, 1]\ndelay_weights = [1]\n",
                        "spreads.delay_weights"),
                       ("[other]\n", "expected a [spreads] table"),
                       ("[spreads\n", "invalid TOML")):
        p.write_text(text)
        with pytest.raises(InputError, match="s.toml") as err:
            read_spreads(p)
        assert what in str(err.value)
    with pytest.raises(ParameterError):
        MonteCarloSpreads(delay_samples=(-1,), delay_weights=(1,))


def test_monte_carlo_in_process_against_the_single_evaluation(tmp_path):
    w = TABLE1.save(tmp_path / "w.npz")
    res = run_monte_carlo(paper_rig(), w, 3, seed=5, scheduler=SYNCHRONOUS)
    d = res.draws
    assert list(d["index"]) == [0, 1, 2]
    np.testing.assert_allclose(d["ratio"], d["ccnn_rms_error_m"] / d["cc_rms_error_m"])
    assert res.summary["median"] == pytest.approx(float(np.median(d["ratio"])))
    worst = res.summary["worst"]
    assert worst["ratio"] == d["ratio"].max()
    # rig i is an ordinary evaluation of the drawn rig with noise seed seed + 1 + i
    from frictionnet.evaluation import ExperimentSettings, run_comparison
    from frictionnet.rig import rig_from_dict

    rig = rig_from_dict(worst["rig"])
    one = run_comparison(rig, TABLE1, ExperimentSettings(seed=5 + 1 + int(worst["index"])),
                         controllers=("cc", "ccnn"))
    assert one.metrics["ccnn"]["rms_error_m"] == worst["ccnn_rms_error_m"]


def test_cli_monte_carlo_writes_summary_json_and_figure(tmp_path, capsys):
    w = TABLE1.save(tmp_path / "w.npz")
    out = tmp_path / "mc.json"
    status, stdout, err = run_main(["evaluate", "--weights", w, "--monte-carlo", "2",
                                    "--scheduler", SYNCHRONOUS, "--json", out, "--report",
                                    tmp_path / "mc.md"], capsys)
    assert status == 0, err
    assert "CCNN/CC RMS tracking-error ratio over 2 rigs: median" in stdout
    doc = json.loads(out.read_text())
    assert len(doc["draws"]) == 2 and doc["seed"] == 0
    assert doc["summary"]["worst"]["rig"]["cylinder"]["mass_kg"] > 0
    assert (tmp_path / "mc.png").stat().st_size > 10_000
    assert "![Monte Carlo](mc.png)" in (tmp_path / "mc.md").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text("[spreads]\nfriction = 1\n")
    for argv, what in ((["--spreads", bad], "spreads.friction"),
                       (["--sweep"], "--sweep and --monte-carlo"),
                       (["--scheduler", "nowhere:x"], "--scheduler"),
                       (["--trajectory", "excitation"], "--monte-carlo")):
        status, _, err = run_main(["evaluate", "--weights", w, "--monte-carlo", "2",
                                   "--json", tmp_path / "x.json", *argv], capsys)
        assert status == 2 and what in err, (argv, err)
        assert err.count("\n") == 1
    assert not (tmp_path / "x.json").exists()


@pytest.mark.slow
def test_monte_carlo_gives_the_same_draws_on_a_local_cluster(tmp_path):
    w = TABLE1.save(tmp_path / "w.npz")
    a = run_monte_carlo(paper_rig(), w, 12, seed=2, scheduler=SYNCHRONOUS)
    b = run_monte_carlo(paper_rig(), w, 12, seed=2, workers=2)
    assert "2 workers" in b.engine
    assert a.draws.equals(b.draws) and a.summary == b.summary
