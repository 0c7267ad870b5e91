"""The README's example runs as written and prints what it says."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_starts_with_the_two_setup_commands():
    text = README.read_text()
    block = re.search(r"```sh\n(.*?)```", text, re.S).group(1).strip().splitlines()
    assert text.index("```sh") < 20
    assert block == ['pip install ".[all]" && rotflow demo', 'pip install -e ".[test]" && python -m pytest']
    image = re.search(r"!\[[^]]*\]\(([^)]+\.png)\)", text).group(1)
    assert (README.parent / image).is_file()


def test_readme_python_example_runs(capsys):
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    exec(compile(code, str(README), "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert float(out[0]) < 1e-12
    assert float(out[1]) < 1
    assert "0.7071" in out[2]


def test_readme_lists_every_page_of_docs():
    text = README.read_text(encoding="utf-8")
    docs = text.split("## Documentation", 1)[1].split("\n## ", 1)[0]
    missing = [p.name for p in sorted((README.parent / "docs").glob("*.md")) if f"(docs/{p.name})" not in docs]
    assert not missing, f"README's documentation list leaves out {missing}"
