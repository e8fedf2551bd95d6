"""The reward plateau of a training run: curves whose plateau is known by construction."""
import math

import numpy as np
import pytest
import yaml

from nermo_policy.plateau import binned, main, plateau, stages, table


def episodes(curve, total=200_000, length=50, noise=0.5, seed=0):
    """Episodes of `length` strides up to `total`, each ending at t with reward curve(t) + noise."""
    t = np.arange(length, total + 1, length, dtype=float)
    return t, np.array([curve(x) for x in t]) + np.random.default_rng(seed).normal(0.0, noise, t.size)


def logistic(t, mid=40_000.0, width=5_000.0, top=10.0):
    return top / (1.0 + math.exp(-(t - mid) / width))


def test_bins_are_episode_means_by_the_strides_they_ended_at_and_a_partial_last_bin_is_dropped():
    starts, means = binned([5, 8, 10, 12, 15, 20, 25, 26, 28, 30, 31], [1, 2, 3, 5, 6, 7, 0, 2, 4, 6, 99], 10)
    # (0, 10]: 1, 2, 3; (10, 20]: 5, 6, 7; (20, 30]: 0, 2, 4, 6; (30, 40]: 99 alone, under half of the
    # median 3 episodes per bin -> dropped (the run's last, partial update)
    assert starts.tolist() == [0, 10, 20] and means.tolist() == [2.0, 6.0, 3.0]
    with pytest.raises(ValueError, match="at least 1 stride"):
        binned([1], [1], 0)


def test_a_logistic_rise_plateaus_where_it_passes_90_percent_of_its_rise():
    # 10 / (1 + exp(-(t - 40k) / 5k)) passes 9 at t = 40k + 5k ln 9 = 51.0k: the episodes of the
    # bin (40k, 50k] average ~7.3, those of (50k, 60k] ~9.5, so the plateau starts with the 50k bin
    t, r = episodes(logistic)
    p = plateau(t, r)
    assert p.kind == "plateau" and p.at == 50_000
    assert p.bins == 20 and p.final == pytest.approx(10.0, abs=0.05) and p.start == pytest.approx(0.0, abs=0.05)
    # a later rise, the same shape: the plateau moves with it
    assert plateau(*episodes(lambda x: logistic(x, mid=100_000.0))).at == 110_000
    # the same curve falling instead of rising is not a plateau of the reward
    assert plateau(t, -r).kind == "fell" and plateau(t, -r).at is None


def test_a_run_still_rising_at_its_end_has_no_plateau_and_a_flat_one_is_on_it_from_the_start():
    rising = plateau(*episodes(lambda x: x / 10_000.0))           # a straight line: the last fifth rises 4 of 20
    assert rising.kind == "rising" and rising.at is None
    assert rising.tail_rise == pytest.approx(3.0, abs=0.1)        # its bins 160k..190k: 3 per 30k
    flat = plateau(*episodes(lambda x: 5.0, seed=3))              # a fine-tune from a trained parent
    assert flat.kind == "flat" and flat.at == 0
    # levelling off late: the line flattens at 150k, so the plateau starts near there
    late = plateau(*episodes(lambda x: min(x, 150_000.0) / 10_000.0, total=300_000))
    assert late.kind == "plateau" and 130_000 <= late.at <= 150_000


def test_too_short_a_run_is_an_error():
    with pytest.raises(ValueError, match=r"4 bins .*\(need 5\)"):
        plateau(*episodes(logistic, total=40_000))


def make_run(root, name, t, r, init_from=None):
    run = root / name
    (run / "monitor").mkdir(parents=True)
    lengths = np.diff(np.concatenate([[0.0], t])).astype(int)
    rows = "".join(f"{x},{n},{i * 0.1},{x > 5},1.0\n" for i, (x, n) in enumerate(zip(r, lengths)))
    (run / "monitor" / "env0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t,success,progress\n' + rows)
    cfg = {"terrain": "flat", "seed": 0, "init_from": init_from,
           "meta": {"command": f"./nermo train --terrain flat --out runs/{name}"}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    return run


def test_a_curriculum_stage_counts_after_its_parents_strides(tmp_path, capsys):
    parent = make_run(tmp_path, "first", *episodes(logistic, total=100_000))
    child = make_run(tmp_path, "second", *episodes(lambda x: logistic(x, mid=20_000.0) - 5.0, total=100_000, seed=1),
                     init_from="runs/first")
    reps = stages(child, pool=[parent, child])
    assert [r.run.name for r in reps] == ["first", "second"]
    assert [r.before for r in reps] == [0, 100_000]
    # the second stage's rise passes 90 % at 20k + 11.0k: the 30k bin; 100k + 30k along the chain
    assert reps[1].reward.at == 30_000 and reps[1].before + reps[1].reward.at == 130_000
    assert main([str(child), "--search", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "30k / 130k" in out and "50k / 50k" in out
    # a stage two chains share is one row
    rows = table({"second": reps, "first": stages(parent, pool=[parent])}).splitlines()[1:]
    assert [r.split()[1].rsplit("/", 1)[1] for r in rows] == ["first", "second"]
    assert main([str(child), "--search", str(tmp_path), "--markdown"]) == 0
    assert capsys.readouterr().out.startswith("| policy | stage |")


def test_bad_arguments_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path / "nowhere")])
    assert exc.value.code == 2 and "no directory" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "no monitor" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path / "empty"), "--bin", "0"])
    assert exc.value.code == 2
