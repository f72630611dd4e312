"""`import hdmnet`: readers against NumPy's own bytes, registration against known transforms and against the CLI."""
import json
import os
import subprocess
import threading

import numpy as np
import pytest

import hdmnet

HERE = os.path.dirname(os.path.abspath(__file__))


def box_faces(rng, centre, size, n):
    """n points on the vertical faces and the top of an axis-aligned box standing on the ground."""
    pts = rng.uniform(-0.5, 0.5, (n, 3)) * size
    face = rng.integers(0, 5, n)
    for f, (axis, side) in enumerate([(0, -0.5), (0, 0.5), (1, -0.5), (1, 0.5), (2, 0.5)]):
        pts[face == f, axis] = side * size[axis]
    return pts + centre + [0, 0, size[2] / 2]


def scene(seed, n=60000):
    """A street-like scene in the sensor frame (KITTI axes, ground at z = -1.7): building fronts along both axes,
    parked cars and poles, so that every direction of motion is observable."""
    rng = np.random.default_rng(seed)
    k = n // 6
    ground = np.c_[rng.uniform(-40, 40, k), rng.uniform(-40, 40, k), np.full(k, -1.7) + rng.normal(0, 0.02, k)]
    parts = [ground]
    for centre, size in [((0, 10, -1.7), (80, 0.5, 8)), ((0, -13, -1.7), (80, 0.5, 6)),
                         ((36, 0, -1.7), (0.5, 26, 10)), ((-30, -5, -1.7), (0.5, 16, 7))]:
        parts.append(box_faces(rng, np.array(centre), np.array(size), k // 2))
    for i in range(12):  # cars
        centre = np.array([rng.uniform(-25, 30), rng.choice([-9.0, 6.5]) + rng.uniform(-0.5, 0.5), -1.7])
        parts.append(box_faces(rng, centre, np.array([4.2, 1.8, 1.5]), k // 6))
    for x, y in [(5, 8), (-8, 8.5), (15, -11), (25, 8), (-20, -11), (30, -10)]:
        a = rng.uniform(0, 2 * np.pi, k // 8)
        parts.append(np.c_[x + 0.3 * np.cos(a), y + 0.3 * np.sin(a), rng.uniform(-1.7, 4, k // 8)])
    xyz = np.vstack(parts).astype(np.float32)
    return np.c_[xyz, rng.uniform(0, 1, len(xyz)).astype(np.float32)]


def transform(yaw_deg, t):
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


def moved(cloud, T):
    """The cloud's points expressed in a frame where they appear moved by T (x' = T x)."""
    out = cloud.copy()
    out[:, :3] = (cloud[:, :3].astype(np.float64) @ T[:3, :3].T + T[:3, 3]).astype(np.float32)
    return out


def errors(T, T_gt):
    d = np.linalg.inv(T_gt) @ T
    rte = np.linalg.norm(d[:3, 3])
    rre = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
    return rte, rre


def test_read_point_cloud_returns_the_kitti_bytes(tmp_path):
    cloud = scene(1, 3000)
    path = tmp_path / "scan.bin"
    cloud.tofile(path)  # KITTI .bin: N x 4 float32
    back = hdmnet.read_point_cloud(str(path))
    assert back.dtype == np.float32 and back.shape == cloud.shape
    np.testing.assert_array_equal(back, cloud)


def test_bad_files_and_arrays_are_clear_errors(tmp_path):
    with pytest.raises(OSError, match="missing.bin"):
        hdmnet.read_point_cloud(str(tmp_path / "missing.bin"))
    (tmp_path / "odd.bin").write_bytes(b"\0" * 10)  # not a whole number of points
    with pytest.raises(OSError, match="odd.bin"):
        hdmnet.read_point_cloud(str(tmp_path / "odd.bin"))
    good = scene(2, 2000)
    with pytest.raises(ValueError, match="N x 3 or N x 4"):
        hdmnet.register(good[:, :2], good, method="identity")
    bad = good.copy()
    bad[5, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        hdmnet.register(bad, good, method="identity")
    with pytest.raises(RuntimeError, match="unknown method 'icp'"):
        hdmnet.register(good, good, method="icp")


def test_methods_lists_the_classical_ones_and_hdmnet():
    names = [n for n, _ in hdmnet.methods()]
    for n in ["identity", "icp_p2p", "icp_p2pl", "fgr", "ransac", "hdmnet", "hdmnet_icp", "hdmnet_icp_fast",
              "hdmnet_robust"]:
        assert n in names


# ICP refines to millimetres; RANSAC's inliers are within 0.45 m (1.5 voxels), its estimate to about a voxel.
@pytest.mark.parametrize("method,max_rte_m,max_rre_deg", [("icp_p2pl", 0.05, 0.1), ("ransac", 0.3, 0.5)])
def test_classical_methods_recover_a_known_transform(method, max_rte_m, max_rre_deg):
    source = scene(3)
    T_gt = transform(3.0, [0.6, -0.3, 0.05])
    target = moved(source, T_gt)
    r = hdmnet.register(source, target, method=method, seed=1)
    assert r.valid, r.message
    assert r.T_target_source.shape == (4, 4) and r.T_target_source.dtype == np.float64
    rte, rre = errors(r.T_target_source, T_gt)
    assert rte < max_rte_m and rre < max_rre_deg, (rte, rre)
    assert {"preprocess", "method", "end_to_end"} <= set(r.timings_ms)
    # xyz alone gives the same answer: intensity is not used by these methods.
    r3 = hdmnet.register(source[:, :3], target[:, :3], method=method, seed=1)
    np.testing.assert_allclose(r3.T_target_source, r.T_target_source, atol=1e-6)


def pair_files_and_cli(tmp_path, seed, yaw_deg, t):
    """A scene and its moved copy written as KITTI .bin files, and the CLI to compare with (skips without it)."""
    scene(seed).tofile(tmp_path / "s.bin")
    moved(scene(seed), transform(yaw_deg, t)).tofile(tmp_path / "t.bin")
    cli = os.environ.get("HDMNET_CLI")
    if not cli:
        pytest.skip("HDMNET_CLI is not set (ctest sets it)")
    return cli


def test_hdmnet_equals_the_command_line_tool(tmp_path):
    """The module and `hdmnet register --json` are one code path: same files, same seed, same transform."""
    cli = pair_files_and_cli(tmp_path, 4, 2.0, [0.8, 0.3, 0.0])
    for refine in [None, "icp", "icp_fast"]:
        args = [cli, "register", str(tmp_path / "s.bin"), str(tmp_path / "t.bin"), "--json", "--seed", "5"]
        if refine:
            args += ["--refine", refine]
        out = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
        r = hdmnet.register(hdmnet.read_point_cloud(str(tmp_path / "s.bin")),
                            hdmnet.read_point_cloud(str(tmp_path / "t.bin")), refine=refine, seed=5)
        assert r.method == ("hdmnet_" + refine if refine else "hdmnet")
        np.testing.assert_allclose(r.T_target_source, np.array(out["T_target_source"]), atol=1e-6)
        assert r.confidence == pytest.approx(out["confidence"], abs=1e-6)
        assert r.valid == out["valid"]
        # The verification after the estimate: the same measurements both ways.
        assert set(r.verification) == {"overlap", "constraint", "slip_ratio", "slip_m", "turn_ratio", "turn_deg",
                                       "passed"}
        assert 0.0 <= r.verification["overlap"] <= 1.0
        assert r.verification["overlap"] == pytest.approx(out["verification"]["overlap"], abs=1e-9)
        assert bool(r.verification["passed"]) == out["verification"]["passed"]


def test_the_robust_mode_is_the_command_line_tools(tmp_path):
    """register(robust=True) is `hdmnet register --robust`: the same hypotheses, the same one kept."""
    cli = pair_files_and_cli(tmp_path, 6, 60.0, [0.5, 0.2, 0.0])
    r = hdmnet.register(hdmnet.read_point_cloud(str(tmp_path / "s.bin")),
                        hdmnet.read_point_cloud(str(tmp_path / "t.bin")), robust=True, seed=2)
    assert r.method == "hdmnet_robust"
    assert "hypotheses" in r.message or "fallback" in r.message, r.message
    assert r.timings_ms["network"] > 0 and r.timings_ms["end_to_end"] >= r.timings_ms["method"]
    out = json.loads(subprocess.run([cli, "register", str(tmp_path / "s.bin"), str(tmp_path / "t.bin"), "--json",
                                     "--robust", "--seed", "2"], check=True, capture_output=True, text=True).stdout)
    assert out["robust"] and out["method"] == "hdmnet_robust"
    if "fallback" not in r.message:  # RANSAC's OpenMP threads may pick other samples: compare the network's only
        np.testing.assert_allclose(r.T_target_source, np.array(out["T_target_source"]), atol=1e-6)
        assert r.confidence == pytest.approx(out["confidence"], abs=1e-6)
    with pytest.raises(ValueError, match="robust"):
        hdmnet.Registration("hdmnet", robust=True, refine="icp")


def test_a_registration_object_is_reusable_and_deterministic():
    reg = hdmnet.Registration("icp_p2pl", seed=3)
    source = scene(5)
    target = moved(source, transform(1.0, [0.5, 0.2, 0.0]))
    a = reg.register(source, target)
    b = reg.register(source, target)
    # Open3D's OpenMP reductions sum in a varying order: equal to rounding (docs/guide/evaluating.md "The classical
    # baselines").
    np.testing.assert_allclose(a.T_target_source, b.T_target_source, atol=1e-9)
    with pytest.raises(ValueError, match="refine"):
        hdmnet.Registration("hdmnet", refine="gicp")
    with pytest.raises(ValueError, match="model= is for method 'hdmnet'"):
        hdmnet.Registration("ransac", model="x.pt")


def test_the_gil_is_released_while_registering():
    """Another Python thread runs while a registration is inside C++: it counts far past what the moments
    before and after the call would allow."""
    source = scene(6)
    target = moved(source, transform(3.0, [1.0, 0.0, 0.0]))
    reg = hdmnet.Registration("ransac", seed=2)
    started = threading.Event()
    count = 0

    def work():
        started.set()
        reg.register(source, target)

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    while t.is_alive():
        count += 1
    t.join()
    assert count > 10000, count


def test_four_python_threads_sharing_a_registration_give_the_serial_results():
    """One Registration per method serves 4 Python threads at once (each call releases the GIL): every result is
    the serial run's, bit for bit. The classical stages run on 1 OpenMP thread (threads=1): Open3D's reductions
    sum in a varying order on more, serial runs included."""
    pairs = [(scene(30 + k), transform(4.0 * k, [1.5, -0.5 * k, 0.0])) for k in range(2)]
    pairs = [(moved(s, np.linalg.inv(T)), s) for s, T in pairs]  # the target is the source moved by T
    regs = [hdmnet.Registration("hdmnet", seed=4, threads=1),
            hdmnet.Registration("hdmnet", refine="icp_fast", seed=4, threads=1),
            hdmnet.Registration("ransac", seed=4, threads=1)]
    jobs = [(r, p) for r in regs for p in pairs]
    serial = [r.register(*p) for r, p in jobs]
    results = [[None] * len(jobs) for _ in range(4)]

    def work(t):
        for k in range(len(jobs)):
            j = (k + t) % len(jobs)  # each thread in another order
            results[t][j] = jobs[j][0].register(*jobs[j][1])

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for t in range(4):
        for j, expected in enumerate(serial):
            got = results[t][j]
            assert np.array_equal(got.T_target_source, expected.T_target_source), (t, j)
            assert got.confidence == expected.confidence and got.valid == expected.valid, (t, j)
            assert got.message == expected.message, (t, j)


def first_listed_pair(dataset, pairs_dir, sequence):
    """The source and target scans and T_target_source of the first pair in a shared real set's pair list (skips the
    test when the project's shared data is absent)."""
    shared = os.environ.get("HDMNET_SHARED_DIR", os.path.join(HERE, "..", "..", "..", "shared"))
    root = os.path.join(shared, "data", dataset)
    if not os.path.isdir(root):
        pytest.skip(f"{root} is absent (the project's shared data)")
    line = open(os.path.join(root, pairs_dir, f"{sequence}.txt")).read().split("\n")[0].split()
    # A pair line: source frame, target frame, then the 3x4 row-major T_target_source (kitti00/README.md).
    T_gt = np.eye(4)
    T_gt[:3, :] = np.array([float(v) for v in line[2:14]]).reshape(3, 4)
    velo = os.path.join(root, "sequences", sequence, "velodyne")
    src, tgt = (hdmnet.read_point_cloud(os.path.join(velo, f"{int(f):06d}.bin")) for f in line[:2])
    return src, tgt, T_gt


def test_real_kitti_pair_with_the_shipped_model():
    src, tgt, T_gt = first_listed_pair("kitti00", "pairs_refined", "00")
    if not hdmnet.shipped_model():
        pytest.skip("no shipped model in this build")
    r = hdmnet.register(src, tgt, refine="icp")
    rte, rre = errors(r.T_target_source, T_gt)
    assert r.valid and rte < 2.0 and rre < 5.0, (rte, rre)  # the benchmark's success criterion
    assert r.verification["passed"] == 1.0 and r.verification["overlap"] > 0.5, r.verification


def test_the_model_for_a_sensor_registers_its_scans_in_their_own_axes_and_warns_about_others():
    src, tgt, T_gt = first_listed_pair("nuscenes_lidar_top", "pairs", "91")
    model = hdmnet.shipped_model("nuscenes")
    if not model:
        pytest.skip("no shipped HDL-32E model in this build")
    assert model.endswith("hdmnet_hdl32e.pt") and hdmnet.shipped_model("vlp16") == ""
    r = hdmnet.register(src, tgt, model=model)  # no mounting given: the model's own (LIDAR_TOP, x right)
    rte, rre = errors(r.T_target_source, T_gt)
    assert rte < 2.0 and rre < 5.0 and r.warning == "", (rte, rre, r.warning)
    kitti = hdmnet.Registration("hdmnet", options={"sensor_mounting": "nuscenes"}).register(src, tgt)  # KITTI model
    assert "(hdl64e)" in kitti.warning, kitti.warning
