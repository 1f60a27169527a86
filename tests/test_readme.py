"""The README's example prints what the README says, and the main command prints the paper's table."""

import contextlib
import io
import re

from problems import PAPER_RATIOS, ROOT

from tracker import cli


def _blocks(text: str, lang: str) -> list[str]:
    """Fenced code blocks whose opening fence names ``lang`` ("" for a bare fence)."""
    blocks, current, opened = [], None, None
    for line in text.splitlines():
        if line.startswith("```"):
            if current is None:
                current, opened = [], line[3:].strip()
            else:
                if opened == lang:
                    blocks.append("\n".join(current))
                current = None
        elif current is not None:
            current.append(line)
    return blocks


def test_readme_example_prints_its_expected_output(monkeypatch):
    readme = (ROOT / "README.md").read_text()
    code, expected = _blocks(readme, "python")[0], _blocks(readme, "")[0]
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    assert out.getvalue().strip() == expected.strip()


def test_demo_prints_the_papers_values_beside_ours(capsys):
    """`tracker demo`: for orders 1-3 the tracker column equals the paper column, to 4 decimals."""
    assert cli.main(["demo"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if re.match(r"^[1-6]\s", line)]
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    for row in rows[:3]:
        i = int(row[0])
        assert float(row[1]) == float(row[2]) == PAPER_RATIOS["joint3"][i - 1]
        assert float(row[3]) == float(row[4]) == PAPER_RATIOS["joint1"][i - 1]
