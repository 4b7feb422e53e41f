"""proxexp report: fills a Markdown file's generated blocks from run records and checks them."""

import shutil
import subprocess
from pathlib import Path

import pytest
from analysis_fixtures import write_sweep
from test_analysis_cloud import add_cloud_columns
from typer.testing import CliRunner

from proxexp.analysis import analyze
from proxexp.analysis.stats import pairwise_tests, stats_markdown
from proxexp.analysis.table import table1, table1_markdown
from proxexp.cli import app
from proxexp.publish.blocks import BlockError, fill, find_blocks
from proxexp.publish.render import not_committed

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def committed_records(sweep: Path) -> Path:
    """The sweep as results/reference/ holds it: no per-step logs or particle clouds."""
    for trials in sweep.glob("*/trials"):
        shutil.rmtree(trials)
    for name in ("table1.md", "report.md"):
        (sweep / "analysis" / name).unlink(missing_ok=True)
    return sweep


@pytest.fixture(scope="module")
def records(tmp_path_factory) -> Path:
    """A small analysed sweep (4 trials per modality), in a folder of its own, as records."""
    base = tmp_path_factory.mktemp("repo")
    sweep = write_sweep(base / "results" / "reference" / "small", n_trials=4)
    add_cloud_columns(sweep)
    analyze([sweep])
    committed_records(sweep)
    return base


def page(kinds: list[str]) -> str:
    blocks = "\n".join(
        f"<!-- report: {kind} results/reference/small -->\nstale\n<!-- /report -->\n\n"
        for kind in kinds
    )
    return f"# Results\n\nText before.\n\n{blocks}Text after | kept.\n"


def run(base: Path, monkeypatch, *args: str):
    monkeypatch.chdir(base)
    return runner.invoke(app, ["report", *args])


def test_fills_table1_and_stats_with_the_analysis_tables(records, monkeypatch):
    doc = records / "doc.md"
    doc.write_text(page(["table1", "stats"]))
    result = run(records, monkeypatch, "doc.md")
    assert result.exit_code == 0, result.output
    text = doc.read_text()
    from proxexp.analysis import load_results

    loaded = load_results([records / "results/reference/small"], problems=[])
    assert table1_markdown(table1(loaded)).strip() in text
    assert stats_markdown(pairwise_tests(loaded)).strip() in text
    assert "stale" not in text
    assert text.startswith("# Results\n\nText before.\n\n")
    assert text.endswith("Text after | kept.\n")


def test_check_passes_on_filled_blocks_and_names_a_hand_edited_one(records, monkeypatch):
    doc = records / "check.md"
    doc.write_text(page(["table1", "findings", "workspace", "cloud"]))
    assert run(records, monkeypatch, "check.md").exit_code == 0
    filled = doc.read_text()
    ok = run(records, monkeypatch, "check.md", "--check")
    assert ok.exit_code == 0, ok.output
    blocks = find_blocks(filled)
    cloud = next(b for b in blocks if b.kind == "cloud")
    edited_body = cloud.body.replace("0.", "9.", 1)
    assert edited_body != cloud.body
    doc.write_text(filled.replace(cloud.body, edited_body))
    bad = run(records, monkeypatch, "check.md", "--check")
    assert bad.exit_code == 1
    assert f"check.md:{cloud.line}: cloud results/reference/small: differs" in bad.output
    assert "table1" not in bad.output  # only the edited block is named
    assert doc.read_text() == filled.replace(cloud.body, edited_body)  # --check writes nothing


def test_workspace_pools_conditions_per_modality(records, monkeypatch):
    doc = records / "ws.md"
    doc.write_text(page(["workspace"]))
    run(records, monkeypatch, "ws.md")
    rows = [line for line in doc.read_text().splitlines() if line.startswith("| ")]
    assert [r.split("|")[1].strip() for r in rows[1:]] == ["Fiducial", "Proximity", "Tactile"]


def test_missing_records_say_so_and_check_passes(tmp_path, monkeypatch):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- report: table1 results/reference/not_yet -->\n<!-- /report -->\n")
    assert run(tmp_path, monkeypatch, "doc.md").exit_code == 0
    assert not_committed([Path("results/reference/not_yet")]) in doc.read_text()
    assert run(tmp_path, monkeypatch, "doc.md", "--check").exit_code == 0


def test_bench_block_tabulates_key_value_lines(tmp_path, monkeypatch):
    (tmp_path / "bus.txt").write_text(
        "timing 200 ticks\nbus_tick_ms=4.16 budget_ms=33.3 ratio=8.0\n"
        "bus_tick_ms=5.32 budget_ms=33.3 ratio=6.3\n"
    )
    doc = tmp_path / "bench.md"
    doc.write_text("<!-- report: bench bus.txt -->\n<!-- /report -->\n")
    assert run(tmp_path, monkeypatch, "bench.md").exit_code == 0
    assert (
        "| bus_tick_ms | budget_ms | ratio |\n|---|---|---|\n| 4.16 | 33.3 | 8.0 |\n"
        "| 5.32 | 33.3 | 6.3 |" in doc.read_text()
    )


def test_a_bench_line_saved_under_a_hands_old_name_shows_its_new_name(tmp_path, monkeypatch):
    # Saved before hand=paper became hand=pinning (decision 0022); the file is left as it is.
    saved = "hand=paper object=box mppi_hz=277.4\nhand=opposed object=box mppi_hz=179.8\n"
    (tmp_path / "mppi.txt").write_text(saved)
    doc = tmp_path / "bench.md"
    doc.write_text("<!-- report: bench mppi.txt -->\n<!-- /report -->\n")
    assert run(tmp_path, monkeypatch, "bench.md").exit_code == 0
    assert "| pinning | box | 277.4 |\n| opposed | box | 179.8 |" in doc.read_text()
    assert (tmp_path / "mppi.txt").read_text() == saved


@pytest.mark.parametrize(
    "text, message",
    [
        ("<!-- report: table1 x -->\nno end\n", "without its closing"),
        ("<!-- report: nonsense -->\n<!-- /report -->\n", "unknown block kind 'nonsense'"),
        ("<!-- report: table1 -->\n<!-- /report -->\n", "needs the records"),
    ],
)
def test_unreadable_blocks_exit_2_and_change_nothing(tmp_path, monkeypatch, text, message):
    doc = tmp_path / "doc.md"
    doc.write_text(text)
    result = run(tmp_path, monkeypatch, "doc.md")
    assert result.exit_code == 2
    assert message in result.output
    assert doc.read_text() == text


def test_nested_block_is_refused():
    with pytest.raises(BlockError, match="inside another"):
        find_blocks("<!-- report: a -->\n<!-- report: b -->\n<!-- /report -->\n<!-- /report -->\n")


def test_fill_leaves_text_outside_blocks_byte_for_byte():
    text = "a\r\n<!-- report: k x -->old<!-- /report -->\n\ttail  \n"
    new, changed = fill(text, lambda block: "NEW")
    assert new == "a\r\n<!-- report: k x -->\n\nNEW\n\n<!-- /report -->\n\ttail  \n"
    assert [b.name for b in changed] == ["k x"]
    assert fill(new, lambda block: "NEW") == (new, [])


def test_the_repositorys_generated_blocks_match_their_records():
    """README.md and docs/*.md as committed: every block is what its records give."""
    files = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))]
    result = subprocess.run(
        ["proxexp", "report", "--check", *files], cwd=ROOT, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_marker_in_a_fenced_example_is_not_a_block():
    text = "```\n<!-- report: table1 x -->\nexample\n<!-- /report -->\n```\n"
    assert find_blocks(text) == []
    assert fill(text, lambda block: "NEW") == (text, [])
