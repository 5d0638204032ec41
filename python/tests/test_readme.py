"""The Python examples of the READMEs run as written (each file's blocks in order, in one
namespace), and the shell example of docs/python.md too."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

FILES = [REPO / "README.md", REPO / "python" / "README.md", REPO / "docs" / "python.md"]


def blocks(path, lang):
    return re.findall(rf"```{lang}\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("path", [p for p in FILES if blocks(p, "python")], ids=lambda p: p.relative_to(REPO).as_posix())
def test_python_blocks_run(path):
    namespace: dict = {}
    for code in blocks(path, "python"):
        exec(compile(code, str(path), "exec"), namespace)
    r = namespace["r"]
    assert r.ok.any() and np.isfinite(r.value[r.ok]).all()


def test_the_one_liner_of_docs_python_md_runs():
    sh = [b for b in blocks(REPO / "docs" / "python.md", "sh") if "python -c" in b][0]
    command = sh[sh.index("python -c") :].replace("\\\n", " ")
    code = re.search(r'python -c "(.*)"', command, flags=re.S).group(1)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert json.loads(out) == [[2.0, 0.0], [0.0, 0.0]]  # x² is reproduced (to 1e-9 here)
