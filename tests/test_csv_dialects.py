"""CSV exports with ';' or tab delimiters, decimal commas and a units row."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli.core.hic import hic
from injurycli.files.readers import read_log

pytestmark = pytest.mark.usefixtures("csv_engine")  # numpy's reader, and pyarrow's (tests/conftest.py)

SCHEMA = "name: s\nunits: {{time: {t}, acceleration: {a}}}\nsegments:\n  head: {{body: head}}\n"


def head_rows(n: int = 301, dt: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * dt
    a = np.zeros((n, 3))
    a[100:201, 2] = 80 * np.sin(np.pi * np.arange(101) / 100)  # g
    return t, a


def export(tmp_path, delimiter: str, units_row: list[str] | None, decimal: str = ".") -> str:
    t, a = head_rows()
    lines = [delimiter.join(["time"] + [f"bodies/head/acceleration.{c}" for c in "xyz"])]
    if units_row:
        lines.append(delimiter.join(units_row))
    for ti, ai in zip(t, a):
        lines.append(delimiter.join(f"{v:.10g}".replace(".", decimal) for v in (ti, *ai)))
    path = tmp_path / "export.csv"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("delimiter, decimal, units_row", [
    (";", ",", ["s", "g", "g", "g"]),
    ("\t", ".", ["[s]", "[g]", "[g]", "[g]"]),
    (";", ".", None),
    (",", ".", ["s", "g", "g", "g"]),
])
def test_dialects_score_the_same(run, tmp_path, delimiter, decimal, units_row):
    path = export(tmp_path, delimiter, units_row, decimal)
    log = read_log(path)
    if units_row:
        assert log.attr("bodies/head/acceleration.x", "unit") == "g"
    schema = tmp_path / "s.yaml"
    schema.write_text(SCHEMA.format(t="s", a="g"))
    result, record = run.json("--schema", schema, path)
    assert result.exit_code == 0, result.stderr
    t, a = head_rows()
    assert record["measures"]["D_H"]["peak"] == pytest.approx(hic(t, np.linalg.norm(a, axis=1), 0.015).value,
                                                              rel=1e-9)


def test_a_units_row_that_disagrees_with_the_schema_is_an_error(run, tmp_path):
    path = export(tmp_path, ";", ["s", "g", "g", "g"], ",")
    schema = tmp_path / "s.yaml"
    schema.write_text(SCHEMA.format(t="s", a="m/s^2"))
    result = run("--schema", schema, path)
    assert result.exit_code == 2
    assert ("export.csv: bodies/head/acceleration.x: the log gives its unit as 'g', the schema's "
            "units.acceleration is 'm/s^2'") in result.stderr
    schema.write_text(SCHEMA.format(t="ms", a="g"))
    result = run("--schema", schema, path)
    assert result.exit_code == 2 and "export.csv: time: the log gives its unit as 's'" in result.stderr
