"""bench --peer's runner (wgpu_cars/qa/peer.py) with a stand-in peer: frames alternate peer / wgpu-cars per configuration,
each peer is compared with its own configurations, a missing peer is one note; the pyrender peer's poses look where
they should (the peers themselves are optional extras, measured by bench --peer, not here)."""

import numpy as np

from wgpu_cars.qa import peer


class FakePeer:
    calls = []

    def __init__(self, size):
        self.triangles = 2

    def frame(self):
        FakePeer.calls.append("peer")
        return np.zeros((2, 2, 3), np.uint8)


def test_rounds_alternate_and_each_peer_gets_its_configurations(gpu, monkeypatch):
    monkeypatch.setitem(peer.PEERS, "pyrender", ("json", "pyrender", FakePeer))  # importable module: "available"
    lines = []
    r = peer.run((32, 18), frames=2, warmup=1, rounds=2, log=lines.append, peers=("pyrender",))
    assert list(r["configs"]) == ["high", "sun+shadow"]
    for c in r["configs"].values():
        assert len(c["wgpu_cars_all"]) == 4 and len(c["pyrender_all"]) == 4 and c["ratio_pyrender"] > 0
    assert len(FakePeer.calls) == 1 + 2 * 2 * 2  # its warm-up, then one frame before each of ours
    assert r["triangles_peer"] == {"pyrender": 2} and any("sun+shadow" in line for line in lines)


def test_a_missing_peer_is_one_note_and_wgpu_cars_is_timed_alone(gpu, monkeypatch):
    monkeypatch.setitem(peer.PEERS, "pyrender", ("no_such_module_here", "pyrender", FakePeer))
    lines = []
    r = peer.run((32, 18), frames=1, warmup=1, rounds=1, log=lines.append, peers=("pyrender",))
    assert "install the pyrender extra" in r["peers"]["pyrender"] and "pyrender_ms" not in r["configs"]["high"]
    assert any(line.startswith("note: pyrender is not installed") for line in lines)


def test_the_pyrender_poses_look_from_the_eye_at_the_target():
    m = peer._look_at((0.0, 3.5, 8.0), (0.0, 1.0, 0.0))
    forward = -m[:3, 2]
    want = np.array([0.0, -2.5, -8.0]) / np.linalg.norm([0.0, -2.5, -8.0])
    assert np.allclose(forward, want) and np.allclose(m[:3, 3], (0.0, 3.5, 8.0)) and np.isclose(np.linalg.det(m[:3, :3]), 1.0)
    sun = -peer._look_at((4.0, 8.0, 5.0), (0.0, 0.0, 0.0))[:3, 2]
    toml = np.array([-0.3963, -0.7926, -0.4954])  # peer.toml's sun direction (the renderer normalises it)
    assert np.allclose(sun, toml / np.linalg.norm(toml), atol=1e-4)
