"""Fig. 6 training curves: monitor files read in episode-end order, curriculum stages chained."""
import pytest
import yaml

from nermo_policy.curves import (RunDirError, lineage, out_index, plot_policies, plot_runs, read_episodes, run_label,
                                 stage_offsets)


def make_run(root, name, lengths, init_from=None, out=None, terrain="flat"):
    run = root / name
    (run / "monitor").mkdir(parents=True)
    rows = "".join(f"{-1.0 + i},{n},{0.5 * (i + 1)},{i % 2 == 1},{1.5}\n" for i, n in enumerate(lengths))
    (run / "monitor" / "env0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t,success,progress\n' + rows)
    cfg = {"terrain": terrain, "seed": 0, "init_from": init_from,
           "meta": {"command": f"./nermo train --terrain {terrain} --out {out or 'runs/' + name}"}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    return run


def test_episodes_are_placed_at_the_cumulative_strides(tmp_path):
    d = read_episodes(make_run(tmp_path, "a", [10, 20, 30]))
    assert d["timesteps"].tolist() == [10, 30, 60]
    assert d["reward"].tolist() == [-1.0, 0.0, 1.0] and d["success"].tolist() == [0, 1, 0]


def test_workers_episodes_are_merged_by_their_strides_not_by_the_wall_clock(tmp_path):
    """Two workers stepping in lockstep: an episode ends when its worker has stepped the sum of
    its lengths; the merge follows that (ties: worker 0 first), whatever the wall-clock column says,
    so a re-run of the same training draws the same curve."""
    run = make_run(tmp_path, "w", [10, 20])                   # worker 0 ends episodes at 10 and 30 strides
    # worker 1 ends at 5, 10 and 40 strides; its t column claims it finished everything first
    (run / "monitor" / "env1.monitor.csv").write_text(
        '#{"t_start": 0}\nr,l,t,success,progress\n5.0,5,0.01,True,1\n6.0,5,0.02,False,1\n7.0,30,0.03,False,1\n')
    d = read_episodes(run)
    assert d["reward"].tolist() == [5.0, -1.0, 6.0, 0.0, 7.0]   # at 5 (w1), 10 (w0, then w1), 30 (w0), 40 (w1)
    assert d["timesteps"].tolist() == [5, 15, 20, 40, 70]


def test_a_curriculum_stage_starts_where_its_plotted_parent_ended(tmp_path):
    a = make_run(tmp_path, "stage_a", [100, 50])                          # 150 strides
    b = make_run(tmp_path, "stage_b", [40], init_from="runs/stage_a")     # after a
    c = make_run(tmp_path, "stage_c", [10], init_from="runs/stage_b/")    # after a + b
    lone = make_run(tmp_path, "lone", [5], init_from="runs/not_plotted")
    loop = make_run(tmp_path, "loop", [5], init_from="runs/loop")         # its own parent
    offsets = stage_offsets([c, lone, b, a, loop])
    assert offsets == {str(a): 0, str(b): 150, str(c): 190, str(lone): 0, str(loop): 0}
    assert stage_offsets([b]) == {str(b): 0}                               # parent not plotted
    # a stage started from a shipped directory (its own path, not the parent's recorded --out)
    shipped = make_run(tmp_path, "shipped_a", [70], out="runs/somewhere_else")
    d = make_run(tmp_path, "stage_d", [5], init_from=str(shipped))
    assert stage_offsets([d, shipped])[str(d)] == 70
    assert "from stage_a" in run_label(b)


def test_plot_and_the_errors(tmp_path):
    a = make_run(tmp_path, "a", [10, 20])
    b = make_run(tmp_path, "b", [10], init_from="runs/a")
    out = plot_runs([a, b], tmp_path / "fig6.png", window=2)
    assert out.stat().st_size > 1000
    with pytest.raises(RunDirError, match="no monitor"):
        read_episodes(tmp_path)
    bad = make_run(tmp_path, "bad", [10])
    (bad / "monitor" / "env0.monitor.csv").write_text("#{}\nr,l,t\nx,1,1\n")
    with pytest.raises(RunDirError, match="malformed"):
        read_episodes(bad)


def test_fig6_legend_beside_the_panels_keeps_their_heights(tmp_path, monkeypatch):
    """With many runs the legend is a column beside both panels; the layout must not shrink the
    reward panel to make room for it (as tight_layout did: a blank band between the panels)."""
    import nermo_policy.curves as curves
    saved = []
    real = curves.save_figure
    monkeypatch.setattr(curves, "save_figure", lambda fig, out, **kw: saved.append(fig) or real(fig, out, **kw))
    runs = [make_run(tmp_path, f"stage_with_a_long_descriptive_name_{i}", [10, 20]) for i in range(30)]
    out = plot_runs(runs, tmp_path / "fig6.png", window=2)
    assert out.stat().st_size > 1000
    reward, success = saved[0].axes
    top, bottom = reward.get_position(), success.get_position()
    assert top.height == pytest.approx(2 * bottom.height, rel=0.05)       # height_ratios 2:1
    assert top.y0 - bottom.y1 < 0.1                                        # no blank band between
    from matplotlib.backends.backend_agg import FigureCanvasAgg           # the saved figure is closed
    renderer = FigureCanvasAgg(saved[0]).get_renderer()
    legend = reward.get_legend().get_window_extent(renderer)
    assert legend.x0 > reward.get_window_extent(renderer).x1              # beside, not over, the curves


def test_a_lineage_follows_init_from_by_path_and_by_recorded_out(tmp_path):
    first = make_run(tmp_path, "moved_first", [10], out="runs/first")            # trained as runs/first, moved
    second = make_run(tmp_path, "second", [10], init_from="runs/first")          # found by its recorded --out
    third = make_run(tmp_path, "third", [10], init_from=str(second))             # found by its path
    assert lineage(third, out_index([first, second, third])) == [first, second, third]
    assert lineage(third) == [second, third]                                     # runs/first not in the pool
    lost = make_run(tmp_path, "lost", [10], init_from="runs/gone")
    assert lineage(lost, out_index([first, second])) == [lost]
    loop = make_run(tmp_path, "loop", [10], init_from="runs/loop")               # its own recorded --out
    assert lineage(loop, out_index([loop])) == [loop]


def test_policies_figure_has_a_column_per_family_and_greys_other_terrains(tmp_path, monkeypatch):
    import nermo_policy.curves as curves
    saved = []
    real = curves.save_figure
    monkeypatch.setattr(curves, "save_figure", lambda fig, out, **kw: saved.append(fig) or real(fig, out, **kw))
    ramp = make_run(tmp_path, "ramp_policy", [10, 20], terrain="ramp:slope_deg=5")
    base = make_run(tmp_path, "stairs_base", [30, 30], terrain="stairs:step_height=0.005")
    stairs = make_run(tmp_path, "stairs_policy", [10], init_from=str(base), terrain="stairs:step_height=0.01")
    spiral = make_run(tmp_path, "spiral_policy", [5, 5], init_from=str(stairs), terrain="spiral:step_height=0.015")
    out = plot_policies([spiral, ramp, stairs, base], tmp_path / "fig6.png", window=1)
    assert out.stat().st_size > 1000
    fig = saved[0]
    titles = [a.get_title() for a in fig.axes[:3]]
    assert [t.split(":")[0] for t in titles] == ["ramp", "stairs", "spiral"]       # the paper's order
    _, stairs_ax, spiral_ax = fig.axes[:3]
    # stairs column: the base stage once (in its own policy's colour), the 10 mm stage after it
    lines = sorted(stairs_ax.get_lines(), key=lambda line: line.get_xdata()[0])
    assert [line.get_xdata().tolist() for line in lines] == [[30, 60], [70]]
    assert lines[0].get_color() != lines[1].get_color()
    assert [t.get_text().split(":")[0] for t in stairs_ax.get_legend().get_texts()] == ["stairs_policy", "stairs_base"]
    # spiral column: the two stairs stages grey, then its own, which starts after 70 strides
    colours = [line.get_color() for line in spiral_ax.get_lines()]
    assert colours[:2] == ["0.65", "0.65"] and colours[2] != "0.65"
    assert spiral_ax.get_lines()[2].get_xdata().tolist() == [75, 80]
    labels = [t.get_text() for t in spiral_ax.get_legend().get_texts()]
    assert labels == ["stages on another terrain family", "spiral_policy: 3 stages, 0.00M strides"]
    with pytest.raises(RunDirError, match="no policy"):
        plot_policies([], tmp_path / "none.png")
