"""The service's --config: the lab's platforms and cueings by name, uploaded TOMLs, API keys with
scopes (read, write, admin), and the file's own checks."""

from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
from _hostile import platform_toml  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

from auditor.core.errors import ConfigError  # noqa: E402
from auditor.serve.app import create_app  # noqa: E402
from auditor.serve.config import load_serve_config, new_key  # noqa: E402
from cueing import load_cueing  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
FAST = {"suggest": "false"}


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A lab's config: a heavier rig by name, the Reid-Nahon tuning as "gentle", three keys."""
    here = tmp_path_factory.mktemp("lab")
    (here / "rigs").mkdir()
    (here / "rigs" / "heavy.toml").write_text(
        platform_toml(**{"payload.mass": 6.0}).replace("Yomchinda Table 1", "heavy")
    )
    (here / "gentle.toml").write_text((ROOT / "cueing" / "presets" / "reid-nahon-1986.toml").read_text())
    keys = {scope: new_key() for scope in ("read", "write", "admin")}
    entries = "".join(f'[keys.{s}-key]\nsha256 = "{d}"\nscopes = ["{s}"]\n' for s, (_, d) in keys.items())
    (here / "lab.toml").write_text(
        '[service]\nmax_upload_mb = 4\n[limits]\njob_time_s = 120\n[platforms]\nheavy = "rigs/heavy.toml"\n'
        f'[cueings]\ngentle = "gentle.toml"\n{entries}'
    )
    config = load_serve_config(here / "lab.toml")
    app = create_app(tmp_path_factory.mktemp("data"), config, workers=1)
    with TestClient(app) as c:
        yield c, {s: {"Authorization": f"Bearer {k}"} for s, (k, _) in keys.items()}, here


def test_the_file_is_read_with_paths_relative_to_it(lab):
    _, _, here = lab
    config = load_serve_config(here / "lab.toml")
    assert config.max_upload_mb == 4 and config.limits.time_s == 120 and config.limits.memory_mb == 4096
    assert config.platforms == {"heavy": (here / "rigs" / "heavy.toml").resolve()}
    assert {k.name: sorted(k.scopes) for k in config.keys} == {
        "read-key": ["read"], "write-key": ["read", "write"], "admin-key": ["admin", "read", "write"]}  # fmt: skip


@pytest.mark.parametrize(
    "text, words",
    [
        ("[servce]\nworkers = 2\n", "unknown table [servce]"),
        ("[service]\nworkrs = 2\n", "unknown key 'workrs' in [service]"),
        ("[service]\nworkers = 0\n", "`service.workers` must be >= 1, got 0"),
        ("[limits]\njob_time_s = -1\n", "`limits.job_time_s` must be >= 0, got -1"),
        ("[limits]\njob_memory_mb = 200\n", "job_memory_mb must be 0 (no limit) or at least 256"),
        ('[platforms]\n"../x" = "a.toml"\n', "a name is letters"),
        ('[keys.ci]\nsha256 = "abc"\nscopes = ["write"]\n', "sha256 must be the key's SHA-256"),
        (f'[keys.ci]\nsha256 = "{"0" * 64}"\nscopes = ["root"]\n', "scopes must be a list of read, write, admin"),
        ("[service\n", "not a valid TOML file"),
    ],
)
def test_a_bad_config_is_one_line_naming_the_file_and_key(tmp_path, text, words):
    path = tmp_path / "lab.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_serve_config(path)
    assert words in str(e.value) and str(path) in str(e.value) and "\n" not in str(e.value)


def test_a_config_platform_that_is_not_valid_stops_the_start(tmp_path):
    (tmp_path / "bad.toml").write_text(platform_toml(**{"payload.mass": -1.0}))
    (tmp_path / "lab.toml").write_text('[platforms]\nbad = "bad.toml"\n')
    with pytest.raises(ConfigError, match=r"\[platforms\] bad: .*mass"):
        create_app(tmp_path / "data", load_serve_config(tmp_path / "lab.toml"))


def test_keys_and_scopes(lab):
    c, keys, _ = lab
    assert c.get("/api/audits").status_code == 401
    assert c.get("/api/audits", headers={"Authorization": "Bearer nope"}).status_code == 401
    assert c.get("/api/audits", headers=keys["read"]).status_code == 200
    files = {"log": ("flight.tlog", SAMPLE.read_bytes())}
    r = c.post("/api/audits", files=files, data=FAST, headers=keys["read"])
    assert r.status_code == 403 and "no write scope" in r.json()["detail"]
    up = {"file": ("x.toml", platform_toml())}
    assert c.post("/api/platforms", files=up, data={"name": "x"}, headers=keys["write"]).status_code == 403
    assert c.get("/healthz").status_code == 200 and c.get("/metrics").status_code == 200  # for the lab's monitoring
    assert c.get("/", follow_redirects=False).headers["location"].startswith("/login")


def test_a_registered_platform_and_cueing_by_name(lab):
    c, keys, _ = lab
    listed = c.get("/api/platforms", headers=keys["read"]).json()["platforms"]
    assert [(p["name"], p["origin"]) for p in listed] == [("heavy", "config")]
    cueings = {p["name"]: p["origin"] for p in c.get("/api/cueings", headers=keys["read"]).json()["cueings"]}
    assert cueings["gentle"] == "config" and cueings["reid-nahon-1986"] == "preset"
    assert "mass = 6.0" in c.get("/api/platforms/heavy", headers=keys["read"]).text
    files = {"log": ("flight.tlog", SAMPLE.read_bytes())}
    job = c.post("/api/audits", params={"wait": "true"}, files=files,
                 data={**FAST, "platform": "heavy", "cueing": "gentle"}, headers=keys["write"]).json()  # fmt: skip
    assert job["status"] == "done" and job["platform"] == "heavy"
    assert job["report"]["platform"]["name"] == "heavy" and job["report"]["platform"]["source"] == "heavy"
    assert job["report"]["cueing"]["name"] == load_cueing("reid-nahon-1986").name  # the file the config names
    default = c.post("/api/audits", params={"wait": "true"}, files=files, data=FAST, headers=keys["write"]).json()
    assert default["id"] != job["id"] and default["report"]["platform"]["source"] == "embedded default"
    listed = c.get("/api/audits", params={"platform": "heavy"}, headers=keys["read"]).json()["audits"]
    assert [a["id"] for a in listed] == [job["id"]]
    r = c.post("/api/audits", files=files, data={**FAST, "platform": "nope"}, headers=keys["write"])
    assert r.status_code == 400 and "no registered platform named 'nope' (registered: heavy" in r.json()["detail"]


def test_an_uploaded_platform_toml_is_validated_and_used(lab):
    c, keys, _ = lab
    files = {
        "log": ("flight.tlog", SAMPLE.read_bytes()),
        "platform": ("rig.toml", platform_toml(**{"payload.mass": 5.0})),
    }
    job = c.post("/api/audits", params={"wait": "true"}, files=files, data=FAST, headers=keys["write"]).json()
    assert job["status"] == "done" and job["platform"].startswith("upload:")
    again = c.post("/api/audits", params={"wait": "true"}, files=files, data=FAST, headers=keys["write"]).json()
    assert again["id"] == job["id"] and again["deduplicated"]  # the same TOML's content is the same configuration
    bad = {"log": files["log"], "platform": ("../../rig.toml", platform_toml(**{"payload.mass": -5.0}))}
    r = c.post("/api/audits", files=bad, data=FAST, headers=keys["write"])
    assert r.status_code == 400 and "mass" in r.json()["detail"] and "\n" not in r.json()["detail"]
    junk = {"log": files["log"], "cueing": ("c.toml", b"\xff\xfe not text")}
    assert "not UTF-8" in c.post("/api/audits", files=junk, data=FAST, headers=keys["write"]).json()["detail"]


def test_an_admin_registers_a_platform(lab):
    c, keys, _ = lab
    form = {"file": ("light.toml", platform_toml(**{"payload.mass": 3.0}))}
    r = c.post("/api/platforms", files=form, data={"name": "light"}, headers=keys["admin"])
    assert r.status_code == 201 and r.json()["name"] == "light"
    assert c.post("/api/platforms", files=form, data={"name": "light"}, headers=keys["admin"]).status_code == 409
    assert c.post("/api/platforms", files=form, data={"name": "light", "replace": "true"},
                  headers=keys["admin"]).status_code == 201  # fmt: skip
    assert c.post("/api/platforms", files=form, data={"name": "heavy", "replace": "true"},
                  headers=keys["admin"]).status_code == 409  # the config file's own names stay its own  # fmt: skip
    assert c.post("/api/platforms", files=form, data={"name": "../etc"}, headers=keys["admin"]).status_code == 400
    bad = {"file": ("b.toml", platform_toml(**{"payload.mass": -3.0}))}
    assert c.post("/api/platforms", files=bad, data={"name": "bad"}, headers=keys["admin"]).status_code == 400
    names = [p["name"] for p in c.get("/api/platforms", headers=keys["read"]).json()["platforms"]]
    assert names == ["heavy", "light"]


def test_an_admin_key_deletes_any_audit(lab):
    c, keys, _ = lab
    files = {"log": ("flight.tlog", SAMPLE.read_bytes())}
    job = c.post("/api/audits", files=files, data={**FAST, "scale": "0.3"}, headers=keys["write"]).json()
    assert c.delete(f"/api/audits/{job['id']}", headers=keys["write"]).status_code == 403
    assert c.delete(f"/api/audits/{job['id']}", headers=keys["admin"]).status_code == 200
