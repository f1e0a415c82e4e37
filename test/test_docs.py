"""Docs that stay true: every command shown in README.md and docs/*.md still parses, every link resolves.

The checks are in ``test/docs_check.py`` (what counts as a command and what is checked: its
module doc); the tests at the end plant a wrong flag, a wrong value, a missing make target, an
undeclared node parameter or launch argument and dead links in a temporary Markdown file, so a
checker that let them through fails here.
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import docs_check
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import results_tables  # noqa: E402  tools/results_tables.py


def _problems(text: str, tmp_path: Path) -> list[str]:
    page = tmp_path / "page.md"
    page.write_text(text)
    return [p for c in docs_check.commands(page) if (p := docs_check.check_command(c))] + \
        docs_check.link_problems(page)


def test_the_readme_opens_with_the_two_commands():
    text = (REPO / "README.md").read_text()
    first_block = docs_check.FENCE.search(text)
    assert first_block and text[:first_block.start()].count("\n") <= 2, "README.md must open with a code block"
    assert [c.argv for c in docs_check.shell_commands(REPO / "README.md", first_block.group(2), 1)] == \
        [("make", "demo"), ("make", "test")]
    assert len(text.splitlines()) <= 220, "README.md is the front page: at most 220 lines (the rest goes in docs/)"


def test_every_command_in_the_docs_parses():
    found = [c for md in docs_check.markdown_files() for c in docs_check.commands(md)]
    kinds = {docs_check._program(c.argv)[0] for c in found}
    assert {"make", "ros2", "script", "file"} <= kinds and len(found) > 50, (kinds, len(found))
    problems = [p for c in found if (p := docs_check.check_command(c))]
    assert not problems, "commands in the docs that no longer parse:\n" + "\n".join(problems)


def test_every_relative_link_in_the_docs_resolves():
    problems = [p for md in docs_check.markdown_files() for p in docs_check.link_problems(md)]
    assert not problems, "\n".join(problems)


def test_every_docs_page_is_in_the_readmes_map():
    readme = (REPO / "README.md").read_text()
    missing = [md.name for md in docs_check.markdown_files()[1:] if f"(docs/{md.name})" not in readme]
    assert not missing, f"docs pages the README's map does not list: {missing}"


def test_the_generated_results_tables_are_the_ones_make_results_writes():
    stale = [str(path) for path, text in results_tables.rendered().items() if path.read_text() != text]
    assert not stale, f"run `make results` (or tools/results_tables.py): stale generated tables in {stale}"


def test_the_results_tables_come_from_the_stored_reports(tmp_path):
    shutil.copytree(REPO / "docs" / "results", tmp_path / "results", ignore=shutil.ignore_patterns("*.png"))
    report = tmp_path / "results" / "test" / "report.json"
    data = json.loads(report.read_text())
    data["main"]["mAP"] = 0.9876
    report.write_text(json.dumps(data))
    files = {"results_md": REPO / "docs" / "results.md", "readme": REPO / "README.md"}
    texts = results_tables.rendered(results_dir=tmp_path / "results", **files)
    assert all("| 98.76 |" in texts[path] and "| 98.76 |" not in path.read_text() for path in files.values())


def test_results_tables_rewrite_only_between_the_markers(tmp_path):
    page = tmp_path / "results.md"
    page.write_text("by hand\n<!-- results -->\nold figures\n<!-- /results -->\nby hand too\n")
    text = results_tables.replace_block(page.read_text(), "results", "new figures", path=page)
    assert text == "by hand\n<!-- results -->\nnew figures\n<!-- /results -->\nby hand too\n"
    with pytest.raises(ValueError, match="results.md: expected one"):
        results_tables.replace_block("no markers\n", "results", "x", path=page)


# --- the checker itself: planted mistakes must be found ----------------------------------------------

GOOD = """# A page

Run `make demo`, `perspectivenet-eval --gt` or `ros2 param set /perspectivenet rectify off`; see
[the ROS page](ros.md#typing-parameters) and ![a figure](overlay.png).

```bash
C=$PN_CACHE; ARGS="--out eval --gravity model"
.venv/bin/perspectivenet-eval --gt $C/test.json --checkpoint model.safetensors $ARGS \\
    --protocol omni3d   # a comment
for g in gt model; do .venv/bin/perspectivenet-eval --gt GT.json --pred p.json --gravity $g --out e_$g; done
.venv/bin/python tools/demo.py --through direct --record-results && make results
ros2 run perspectivenet_ros detector --ros-args -p gravity_source:=fixed -p pitch_deg:=15 -r image:=/cam
ros2 launch perspectivenet_ros detector.launch.py image:=/cam lifecycle:=true
torchrun --nproc_per_node 2 -m perspectivenet_core.engine.cli --data train.json --out runs/x
```
"""


def test_the_checker_passes_a_correct_page(tmp_path):
    for name in ("ros.md", "overlay.png"):
        (tmp_path / name).write_bytes((REPO / "docs" / name).read_bytes())
    assert _problems(GOOD, tmp_path) == []
    assert len(docs_check.commands(tmp_path / "page.md")) == 10  # 7 fenced, 3 inline


@pytest.mark.parametrize("planted, expected", [
    ("```bash\n.venv/bin/perspectivenet-eval --gt GT.json --checkpoint m.safetensors --out e --no-such-flag\n```",
     "unrecognized arguments: --no-such-flag"),
    ("```bash\n.venv/bin/perspectivenet-replay BAG --through dds --out OUT\n```", "invalid choice: 'dds'"),
    ("```bash\n.venv/bin/perspectivenet-train --data train.json \\\n    --out runs/x --iterations 5\n```",
     "unrecognized arguments: --iterations"),
    ("```bash\n.venv/bin/perspectivenet-eval --checkpoint m.safetensors --out e\n```", "required: --gt"),
    ("Inline: `perspectivenet-eval --gt GT.json --boxes xywh`.", "unknown option(s) --boxes"),
    ("```bash\n.venv/bin/python bench/bench_model.py --presets compact --shiped\n```", "unrecognized arguments"),
    ("```bash\n.venv/bin/python tools/no_such_tool.py --out x\n```", "no file tools/no_such_tool.py"),
    ("```bash\nmake demo && make no-such-target\n```", "no make target no-such-target"),
    ("Run `make resuls`.", "no make target resuls"),
    ("```bash\nros2 run perspectivenet_ros detector --ros-args -p gravity:=imu\n```", "-p gravity: not a parameter"),
    ("`ros2 param set /perspectivenet score 0.3`", "score: not a parameter"),
    ("```bash\nros2 run perspectivenet_ros detector_node\n```", "no executable 'detector_node'"),
    ("```bash\nros2 launch perspectivenet_ros detector.launch.py camera:=/cam\n```", "launch argument(s) camera"),
    ("```bash\nros2 launch perspectivenet_ros detector.py\n```", "no launch file launch/detector.py"),
    ("See [the manual](no_such_page.md).", "link to no_such_page.md: no file"),
    ("See ![the figure](results/none.png).", "link to results/none.png: no file"),
    ("See [above](#no-such-heading).", "no heading #no-such-heading in page.md"),
])
def test_the_checker_finds_a_planted_mistake(tmp_path, planted, expected):
    problems = _problems("# A page\n\n" + planted + "\n", tmp_path)
    assert len(problems) == 1 and expected in problems[0], problems
    assert "page.md:" in problems[0]  # the message names the file and line


def test_github_heading_anchors():
    assert docs_check.slug("Two evaluation protocols: `--protocol coop` (default) and `--protocol omni3d`") == \
        "two-evaluation-protocols---protocol-coop-default-and---protocol-omni3d"
    assert docs_check.slug("The pretrained model's first long run (trained, not shipped)") == \
        "the-pretrained-models-first-long-run-trained-not-shipped"
