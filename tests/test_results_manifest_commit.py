"""The code commit a record names: results written by the run itself do not make it dirty."""

from __future__ import annotations

import subprocess

from roboreel.results.manifest import code_commit


def test_a_changed_result_file_is_not_a_dirty_checkout_but_changed_code_is(tmp_path):
    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "table.csv").write_text("a\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    head = code_commit(tmp_path)
    assert head and not head.endswith("+dirty")
    (tmp_path / "results" / "table.csv").write_text("b\n")  # a run re-made its committed table
    assert code_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert code_commit(tmp_path) == head + "+dirty"
