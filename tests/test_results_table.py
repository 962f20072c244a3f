"""The README's headline table is results/table1.md, and that is what results/sweep regenerates;
the tables of other libraries' runs are what their sweeps regenerate."""

import pathlib

import pytest

from tdrl_suite.experiments import reporting

ROOT = pathlib.Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- results/table1.md -->", "<!-- end results/table1.md -->"


def regenerated_table(sweep: str, tmp_path) -> str:
    """table1.md as `launch.report` writes it from the runs that results/<sweep> links."""
    runs = reporting.collect_runs(str(ROOT / "results" / sweep))
    reporting.write_table1(*reporting.table1(runs), str(tmp_path), runs)
    return (tmp_path / "table1.md").read_text().strip()


def test_the_readme_shows_results_table1_as_the_committed_runs_regenerate_it(tmp_path):
    readme = (ROOT / "README.md").read_text()
    assert BEGIN in readme and END in readme
    shown = readme.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    committed = (ROOT / "results" / "table1.md").read_text().strip()
    assert shown == committed
    assert regenerated_table("sweep", tmp_path) == committed


@pytest.mark.parametrize("sweep, table_dir", [("sweep_lib1", "lib1"), ("sweep_lib300", "lib300")])
def test_each_archived_table_is_what_its_sweep_regenerates(tmp_path, sweep, table_dir):
    committed = (ROOT / "results" / table_dir / "table1.md").read_text().strip()
    assert regenerated_table(sweep, tmp_path) == committed
