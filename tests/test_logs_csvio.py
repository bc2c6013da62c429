"""The export CSV is written block-wise with the exact text of numpy.savetxt(fmt="%.12g")."""

import numpy as np

from auditor.core.series import FlightSeries
from auditor.logs import csvio
from auditor.logs.csvio import COLUMNS, read_csv, write_csv


def test_same_text_as_savetxt_across_blocks(tmp_path, monkeypatch):
    monkeypatch.setattr(csvio, "CSV_ROWS", 7)  # several blocks and a short last one
    rng = np.random.default_rng(2)
    n = 50
    t = np.arange(n) / 50.0
    vals = rng.normal(size=(n, 9)) * 10.0 ** rng.integers(-15, 15, (n, 9))
    vals[0] = [0.0, -0.0, 1e-300, 1e300, np.pi, -1 / 3, 12345678901234.5, 1.0, -1.0]
    s = FlightSeries(t_s=t, rpy=vals[:, :3], omega_body=vals[:, 3:6], f_body=vals[:, 6:])
    got = write_csv(s, tmp_path / "a.csv").read_bytes()
    np.savetxt(tmp_path / "b.csv", np.column_stack((t, vals)), delimiter=",", header=",".join(COLUMNS),
               comments="", fmt="%.12g")  # fmt: skip
    assert got == (tmp_path / "b.csv").read_bytes()
    # read back (values a sensor can produce: the reader drops the others, tests/test_logs_sanity.py)
    sound = rng.normal(size=(n, 9)) * 10.0 ** rng.integers(-15, 1, (n, 9))
    s = FlightSeries(t_s=t, rpy=sound[:, :3], omega_body=sound[:, 3:6], f_body=sound[:, 6:])
    back = read_csv(write_csv(s, tmp_path / "c.csv"))
    assert np.allclose(back.rpy, sound[:, :3], rtol=1e-11, atol=0)
