"""gripper_twin.io: atomic writes get the umask's mode (like any new file), and the one data-path function."""
import os
import stat

import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.io import atomic_write_bytes, atomic_write_text, data_path, save_figure

UMASKS = (0o022, 0o077, 0o002)


@pytest.fixture(params=UMASKS, ids=[f"umask{m:03o}" for m in UMASKS])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def _mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def _reference_mode(tmp_path) -> int:
    """The mode a plain open(..., "w") gives a new file under the current umask."""
    ref = tmp_path / "plain.txt"
    with open(ref, "w") as f:
        f.write("x")
    return _mode(ref)


def test_atomic_writes_follow_the_umask(tmp_path, umask):
    want = _reference_mode(tmp_path)
    assert want == 0o666 & ~umask
    atomic_write_bytes(tmp_path / "sub" / "a.bin", b"\x00\x01")
    atomic_write_text(tmp_path / "b.json", "{}")
    atomic_write_text(tmp_path / "b.json", "{\"again\": 1}")    # replacing an existing file
    assert _mode(tmp_path / "sub" / "a.bin") == want and _mode(tmp_path / "b.json") == want
    assert (tmp_path / "b.json").read_text() == "{\"again\": 1}"
    assert [p.name for p in tmp_path.rglob(".*.tmp")] == []        # no temporary file left behind


def test_figures_and_recordings_follow_the_umask(tmp_path, umask):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gripper_twin.replay.recording import AtomicRecording

    want = _reference_mode(tmp_path)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    png = save_figure(fig, tmp_path / "f.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and _mode(png) == want
    with AtomicRecording(tmp_path / "r.rrd", "umask_test") as rec:
        rec.log("x", rec.rr.Scalars(1.0))
    assert _mode(tmp_path / "r.rrd") == want


def test_data_path_is_the_shipped_data():
    from gripper_twin.env.baselines import trained_policy_path
    from gripper_twin.surrogate.table import default_table_path

    assert default_table_path() == data_path("models", "paper_finger", "surrogate.npz")
    assert default_table_path().is_file() and trained_policy_path().is_file()
    assert (data_path("envs") / "paper_gripper.toml").is_file()
    with pytest.raises(ParameterError, match="data kind 'model'; allowed: models, envs"):
        data_path("model")
