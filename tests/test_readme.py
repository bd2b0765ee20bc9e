"""The README's tour must run as printed, and its commands must be the CI's."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _blocks(lang):
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_readme_tour_runs(capsys):
    (code,) = _blocks("python")
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "True" in out                     # the certificate verified
    for kind in ("trajectory", "corrected", "paper"):
        assert kind in out
    assert namespace["cert"].lam == 1.0


def test_readme_starts_with_the_two_commands():
    bash = _blocks("bash")
    assert "examples/reproduce_paper.py --out figures" in bash[0]
    assert "pytest" in bash[1]
    ci = (ROOT / ".ci" / "run").read_text()
    for block in bash[:2]:
        assert block.strip() in ci
