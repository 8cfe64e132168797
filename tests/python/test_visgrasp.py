"""The Python package against the command line and itself (docs/python.md). Run by ctest with
PYTHONPATH at the build's python/ folder and VISGRASP_CLI at the visgrasp binary."""
import json
import os
import pickle
import subprocess

import numpy as np
import pytest

import visgrasp

CLI = os.environ.get("VISGRASP_CLI", "visgrasp")
FAST = dict(no_figures=True, no_dense_hull=True)


@pytest.fixture(scope="module")
def box():
    return visgrasp.render_object("box")


@pytest.fixture(scope="module")
def box_result(box):
    return visgrasp.run(box, hand="radial3", fingers=3, **FAST)


def test_the_python_run_gives_the_cli_grasp(tmp_path, box_result):
    out = tmp_path / "cli"
    subprocess.run([CLI, "-q", "run", "--object", "box", "--hand", "radial3", "--fingers", "3",
                    "--no-figures", "--no-dense-hull", "--out", str(out)], check=True)
    cli = json.loads((out / "result.json").read_text())
    assert box_result.ok, box_result.message
    assert cli["status"] == box_result.to_dict()["status"]
    contacts = np.array([c["position"] for c in cli["grasp"]["contacts"]])
    normals = np.array([c["normal"] for c in cli["grasp"]["contacts"]])
    assert box_result.grasp.contacts.shape == (3, 3)
    np.testing.assert_allclose(box_result.grasp.contacts, contacts, rtol=0, atol=1e-9)
    np.testing.assert_allclose(box_result.grasp.normals, normals, rtol=0, atol=1e-9)
    # The trajectory: as many points as trajectory.json, the same joints.
    traj = json.loads((out / "trajectory.json").read_text())
    assert box_result.trajectory.q.shape == (len(traj["points"]), len(traj["joint_names"]))
    assert box_result.trajectory.joint_names == traj["joint_names"]
    np.testing.assert_allclose(box_result.trajectory.q[-1], traj["points"][-1]["positions"],
                               rtol=0, atol=1e-9)


def test_views_from_numpy_give_the_grasp_of_the_same_views_on_disk(tmp_path):
    folder = tmp_path / "views"
    subprocess.run([CLI, "-q", "render", "--object", "box", "--out", str(folder)], check=True)
    disk = visgrasp.load_views(folder)
    views = []
    for i in range(len(disk)):
        v = disk.view(i)
        # The pose as read (x, y, z, qx, qy, qz, qw): the same bits as views.yaml's reader.
        views.append(visgrasp.View(image=v["image"], mask=v["mask"], K=v["K"],
                                   T_world_cam=v["pose"], dist=v["dist"], name=v["name"]))
    assert views[0].image.dtype == np.uint8 and views[0].image.ndim == 3
    scene = visgrasp.ViewSet(views, support_plane=disk.support_plane)
    assert len(scene) == len(disk) and not scene.truth_known
    a = visgrasp.run(disk, hand="radial3", fingers=3, **FAST)
    b = visgrasp.run(scene, hand="radial3", fingers=3, **FAST)
    assert a.ok and b.ok, (a.message, b.message)
    np.testing.assert_allclose(b.grasp.contacts, a.grasp.contacts, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.trajectory.q, a.trajectory.q, rtol=0, atol=1e-9)
    # The wrist: a rigid transform; a 4x4 camera pose is the same camera to rounding.
    R = b.grasp.wrist[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    v = disk.view(0)
    four = visgrasp.ViewSet([visgrasp.View(image=v["image"], K=v["K"], T_world_cam=v["T_world_cam"])])
    np.testing.assert_allclose(four.view(0)["T_world_cam"], v["T_world_cam"], rtol=0, atol=1e-15)


def test_bad_arrays_are_named(box):
    v = box.view(0)
    good = dict(K=v["K"], T_world_cam=v["T_world_cam"])
    with pytest.raises(ValueError, match=r"views\[0\]\.image: expected dtype uint8"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"].astype(float), **good)])
    with pytest.raises(ValueError, match=r"views\[0\]\.K: expected a 3x3"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"], K=np.eye(4),
                                        T_world_cam=v["T_world_cam"])])
    bad_k = v["K"].copy()
    bad_k[0, 0] = np.nan
    with pytest.raises(ValueError, match=r"views\[0\]\.K: not finite"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"], K=bad_k, T_world_cam=v["T_world_cam"])])
    negative = v["K"].copy()
    negative[0, 0] = -1
    with pytest.raises(ValueError, match=r"fx"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"], K=negative, T_world_cam=v["T_world_cam"])])
    with pytest.raises(ValueError, match=r"views\[0\]\.T_world_cam: the quaternion's norm"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"], K=v["K"], T_world_cam=[0, 0, 1, 0, 0, 0, 2])])
    with pytest.raises(ValueError, match=r"views\[0\]\.T_world_cam: expected a 4x4"):
        visgrasp.ViewSet([visgrasp.View(image=v["image"], K=v["K"], T_world_cam=np.eye(3))])
    with pytest.raises(ValueError, match=r"give an image or a mask"):
        visgrasp.ViewSet([visgrasp.View(**good)])
    with pytest.raises(ValueError, match=r"views: empty"):
        visgrasp.ViewSet([])


def test_bad_options_raise_the_cli_message(box):
    with pytest.raises(ValueError, match=r"--kn"):
        visgrasp.run(box, kn="not-a-number")
    with pytest.raises(ValueError, match=r"not expected"):
        visgrasp.run(box, no_such_option=3)
    with pytest.raises(ValueError, match=r"first argument"):
        visgrasp.run(box, object="teddy")
    # Names that are neither a shipped hand or object nor a file: OSError, the library's line.
    with pytest.raises(OSError, match=r"no_such_hand: no such URDF file"):
        visgrasp.run(box, hand="no_such_hand")
    with pytest.raises(OSError, match=r"no_such_object: no such mesh file"):
        visgrasp.render_object("no_such_object")


def test_results_pickle_and_write(tmp_path, box_result):
    box_result.write(tmp_path / "run")
    on_disk = json.loads((tmp_path / "run" / "result.json").read_text())
    assert on_disk == box_result.to_dict()
    back = pickle.loads(pickle.dumps(box_result))
    np.testing.assert_array_equal(back.grasp.contacts, box_result.grasp.contacts)
    np.testing.assert_array_equal(back.trajectory.q, box_result.trajectory.q)
    assert back.to_dict() == box_result.to_dict() and back.ok
    with pytest.raises(RuntimeError, match=r"before pickling"):
        back.write(tmp_path / "again")


def test_a_hands_fk_and_ik_agree():
    h = visgrasp.Hand("radial3")
    assert len(h.fingers) == 3 and len(h.joint_names[0]) == 4
    assert h.tip_radii == [0.009, 0.009, 0.009]
    q = np.array([0.1, 0.3, 0.4, 0.2])
    p = h.fk(0, q)
    ik = h.ik(0, p)
    assert ik["status"] == "converged" and ik["residual_m"] <= 1e-4  # the IK's tolerance
    np.testing.assert_allclose(np.linalg.norm(h.fk(0, ik["q"]) - p), ik["residual_m"], atol=1e-12)
    with pytest.raises(ValueError, match=r"expected 4 finite joint values"):
        h.fk(0, [0.1])
    with pytest.raises(OSError, match=r"no_such_hand.urdf"):
        visgrasp.Hand("no_such_hand.urdf")
    assert pickle.loads(pickle.dumps(h)).fingers == h.fingers


def test_simulate_gives_run_physics_verdict(box, box_result):
    with_physics = visgrasp.run(box, hand="radial3", fingers=3, physics=True, **FAST)
    expected = with_physics.to_dict()["physics"]
    got = visgrasp.simulate(box_result)
    for key in ("success", "verdict", "object", "model", "directions", "squeeze", "tip_radii_m"):
        assert got[key] == expected[key], key
    assert got["object"] == "true object" and got["mu"] == 0.5
    heavy = visgrasp.simulate(box_result, object_mass=2.0, shake=True)
    assert heavy["mass_kg"] == 2.0 and heavy["shake"] is not None
    with pytest.raises(ValueError, match=r"--object-mass"):
        visgrasp.simulate(box_result, object_mass=-1)
    with pytest.raises(RuntimeError, match=r"before pickling"):
        visgrasp.simulate(pickle.loads(pickle.dumps(box_result)))



def test_the_dexgraspnet_qpos_places_the_fingertips_on_the_contacts(box_result):
    hand = visgrasp.Hand("radial3")
    d = box_result.dexgraspnet(hand)
    qpos = d["qpos"]
    assert d["scale"] == 1.0
    names = [n for f in hand.joint_names for n in f]
    assert set(qpos) == {"WRJTx", "WRJTy", "WRJTz", "WRJRx", "WRJRy", "WRJRz", *names}
    # The wrist from its Euler angles (sxyz: R = Rz Ry Rx) is the planned palm pose.
    rx, ry, rz = qpos["WRJRx"], qpos["WRJRy"], qpos["WRJRz"]
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    R = Rz @ Ry @ Rx
    t = np.array([qpos["WRJTx"], qpos["WRJTy"], qpos["WRJTz"]])
    np.testing.assert_allclose(R, box_result.grasp.wrist[:3, :3], atol=1e-12)
    np.testing.assert_allclose(t, box_result.grasp.wrist[:3, 3], atol=1e-15)
    # Each used finger's fingertip at those joints, placed by that wrist, is on its contact, to the
    # IK residual at the contact (0.1 mm).
    for i, f in enumerate(box_result.grasp.fingers):
        q = [qpos[n] for n in hand.joint_names[f]]
        tip = R @ hand.fk(f, q) + t
        assert np.linalg.norm(tip - box_result.grasp.contacts[i]) < 1e-4
    # In the object's frame: the same grasp seen from a frame 0.1 m along x.
    pose = np.eye(4)
    pose[0, 3] = 0.1
    moved = box_result.dexgraspnet(hand, object_pose=pose)["qpos"]
    assert abs(moved["WRJTx"] - (qpos["WRJTx"] - 0.1)) < 1e-15
    with pytest.raises(ValueError, match="planned with radial3, not radial4"):
        box_result.dexgraspnet(visgrasp.Hand("radial4"))
