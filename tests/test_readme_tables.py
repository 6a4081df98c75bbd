"""README's generated tables equal what their committed JSON gives (reports/tables.py)."""
import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _tables():
    spec = importlib.util.spec_from_file_location("tables", REPO / "reports" / "tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_tables_match_their_json():
    mod = _tables()
    text = (REPO / "README.md").read_text()
    _, changed = mod.render(text)
    assert not changed, f"README tables out of date: {changed}; run python reports/tables.py"


def test_a_changed_number_is_caught():
    mod = _tables()
    text = (REPO / "README.md").read_text()
    blocks = list(mod._BLOCK.finditer(text))
    assert blocks, "README has no generated table"
    m = blocks[0]
    body = m.group("body")
    digit = next(i for i, ch in enumerate(body) if ch.isdigit())
    tampered = body[:digit] + str((int(body[digit]) + 1) % 10) + body[digit + 1:]
    _, changed = mod.render(text[:m.start("body")] + tampered + text[m.end("body"):])
    assert m.group("name") in changed


def test_committed_summaries_are_their_per_shape_records():
    """Each collector's --check: the committed summary is recomputed from its per-shape lines."""
    import subprocess
    import sys

    for script, check in (("reports/eval/nested/collect.py", "--check"), ("reports/eval/multistart/collect.py", "--check"),
                          ("reports/eval/nested/density_collect.py", "--check"),
                          ("reports/refinement/cost_vs_truth.py", "--check"),
                          ("experiments/multistart_selection.py", "check")):
        r = subprocess.run([sys.executable, str(REPO / script), check], capture_output=True, text=True, cwd=REPO)
        assert r.returncode == 0, (script, r.stdout, r.stderr)


def test_an_empty_block_is_caught():
    mod = _tables()
    _, changed = mod.render("x\n<!-- table:demo -->\n<!-- /table:demo -->\n")
    assert changed == ["demo (empty)"]
