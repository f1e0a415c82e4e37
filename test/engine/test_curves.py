"""Learning curves: one run's log, or the logs of consecutive runs (the recipe's two stages) as one history."""
import json

import pytest

from perspectivenet_core.engine.curves import plot_curves, read_stages


def _write_log(path, iters, val_iters=()):
    lines = [{"iter": i, "lr": 1e-3, "loss": 5.0 / i, "loss_cls": 1.0 / i} for i in iters]
    lines += [{"iter": i, "split": "val", "val_loss": 2.0} for i in val_iters]
    path.write_text("".join(json.dumps(r) + "\n" for r in lines))
    return path


def test_consecutive_runs_are_shifted_into_one_history(tmp_path):
    first = _write_log(tmp_path / "a.jsonl", range(1, 31), val_iters=(30,))
    second = _write_log(tmp_path / "b.jsonl", range(1, 11), val_iters=(10,))
    train, val, starts = read_stages([first, second])
    assert [r["iter"] for r in train] == list(range(1, 41))
    assert train[30]["loss"] == 5.0 and train[29]["loss"] == 5.0 / 30  # run 2's first step after run 1's last
    assert [r["iter"] for r in val] == [30, 40] and starts == [30]
    assert read_stages([first])[2] == []


def test_plots_one_run_and_several(tmp_path):
    first = _write_log(tmp_path / "a.jsonl", range(1, 31))
    second = _write_log(tmp_path / "b.jsonl", range(1, 11))
    for logs, name in ((first, "one.png"), ([first, second], "two.png")):
        out = plot_curves(logs, tmp_path / name)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_bad_log_line_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"iter": 1, "lr": 1, "loss": 1}\nnot json\n')
    with pytest.raises(ValueError, match=r"bad.jsonl:2"):
        read_stages([_write_log(tmp_path / "a.jsonl", [1]), bad])


def test_extra_validation_points_join_the_plot(tmp_path, monkeypatch):
    """The recipe draws each stage's final validation mAP; without a logged validation run the panel
    would say 'no validation runs'.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    drawn, original = [], Figure.savefig

    def keep(self, *args, **kwargs):
        drawn.append([line.get_ydata().tolist() for ax in self.axes for line in ax.get_lines()])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    plot_curves([_write_log(tmp_path / "a.jsonl", range(1, 31))], tmp_path / "v.png",
                val_points=[{"iter": 30, "val_mAP@0.15": 0.25}])
    assert [0.25] in drawn[0]
