import mujoco
import numpy as np
import pytest
import torch

from lerobot_index.intent import HAND_SPECS, get_hand_model, list_hand_models

HANDS = list_hand_models()


def _mujoco_fingertips(hand, full_qpos: np.ndarray) -> np.ndarray:
    """Fingertips by MuJoCo's own mj_forward on the same MJCF: body pose @ tip offset."""
    model = mujoco.MjModel.from_xml_string(hand.mjcf_xml)
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(name).id] for name in hand.mjcf_joint_names]
    body_ids = [model.body(name).id for name in hand.fingertip_frames]
    tips = np.empty((len(full_qpos), 5, 3))
    for i, q in enumerate(full_qpos):
        data.qpos[adr] = q
        mujoco.mj_forward(model, data)
        for f, b in enumerate(body_ids):
            tips[i, f] = data.xpos[b] + data.xmat[b].reshape(3, 3) @ hand.fingertip_offsets[f]
    return tips


@pytest.mark.parametrize("name", HANDS)
def test_fingertip_fk_agrees_with_mujoco_mj_forward_within_1mm(name):
    hand = get_hand_model(name)
    rng = np.random.default_rng(0)
    q = hand.normalized_to_joints(rng.uniform(-1, 1, size=(100, 6)))
    ours = hand.fingertips(q)
    theirs = _mujoco_fingertips(hand, hand.full_qpos(q))
    assert np.abs(ours - theirs).max() < 1e-3


@pytest.mark.parametrize("name", HANDS)
def test_fingertip_offsets_are_the_farthest_collision_mesh_vertex_of_each_tip_body(name):
    from lerobot_index.intent.hand_models import HandModel, robosuite_grippers_dir

    hand = HandModel(HAND_SPECS[name], robosuite_grippers_dir())  # robosuite's file, with its meshes
    model = mujoco.MjModel.from_xml_string(hand.mjcf_xml)
    for frame, offset in zip(hand.fingertip_frames, hand.fingertip_offsets, strict=True):
        body = model.body(frame).id
        farthest = None
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != body or model.geom_contype[g] == 0:
                continue
            mesh = model.geom_dataid[g]
            verts = model.mesh_vert[
                model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
            ]
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, model.geom_quat[g])
            in_body = model.geom_pos[g] + verts @ rot.reshape(3, 3).T
            farthest = in_body[np.argmax(np.linalg.norm(in_body, axis=1))]
        assert farthest is not None, f"{frame} has no collision mesh"
        assert np.abs(farthest - offset).max() < 1e-4


@pytest.mark.parametrize("name", HANDS)
def test_actuator_coupling_matches_robosuite_format_action(name):
    import robosuite.models.grippers as grippers

    spec = HAND_SPECS[name]
    gripper = getattr(grippers, spec.robosuite_gripper)(idn=0)
    np.testing.assert_array_equal(gripper.format_action(np.arange(6)), spec.actuator_action_dims)


@pytest.mark.parametrize("name", HANDS)
def test_normalized_and_joint_hand_actions_round_trip(name):
    hand = get_hand_model(name)
    a = np.random.default_rng(1).uniform(-1, 1, size=(50, 6))
    np.testing.assert_allclose(hand.joints_to_normalized(hand.normalized_to_joints(a)), a, atol=1e-12)


@pytest.mark.parametrize("name", HANDS)
def test_half_closed_robosuite_action_is_mid_range(name):
    hand = get_hand_model(name)
    np.testing.assert_allclose(hand.normalized_to_joints(np.zeros(6)), hand.joint_limits.mean(axis=1))


def test_fingertips_accept_any_leading_shape_and_return_the_input_kind():
    hand = get_hand_model("fdh6")
    q = torch.from_numpy(hand.normalized_to_joints(np.random.default_rng(2).uniform(-1, 1, (2, 3, 4, 6))))
    tips = hand.fingertips(q.float())
    assert isinstance(tips, torch.Tensor) and tips.shape == (2, 3, 4, 5, 3) and tips.dtype == torch.float32
    flat = hand.fingertips(q.reshape(-1, 6).numpy())
    assert isinstance(flat, np.ndarray)
    np.testing.assert_allclose(tips.reshape(-1, 5, 3).numpy(), flat, atol=1e-5)


def test_aperture_is_differentiable_through_the_fk():
    hand = get_hand_model("fdh6")
    q = torch.tensor(hand.normalized_to_joints(np.zeros((4, 6))), requires_grad=True)
    hand.aperture(q).sum().backward()
    assert torch.isfinite(q.grad).all() and q.grad.abs().sum() > 0


@pytest.mark.parametrize(
    ("name", "open_mm", "min_mm", "closed_mm"), [("fdh6", 182.5, 13.3, 67.0), ("inspire", 149.4, 26.3, 63.3)]
)
def test_aperture_shrinks_until_thumb_meets_fingers_then_grows_as_fingers_curl_past(
    name, open_mm, min_mm, closed_mm
):
    hand = get_hand_model(name)
    closure = np.linspace(-1, 1, 201)
    d = 1000 * hand.aperture(hand.normalized_to_joints(np.stack([closure] * 5 + [np.ones_like(closure)], -1)))
    turn = int(np.argmin(d))
    assert 0 < turn < len(d) - 1
    assert np.all(np.diff(d[: turn + 1]) < 0) and np.all(np.diff(d[turn:]) > -0.5)  # down, then (almost) up
    assert d[0] == pytest.approx(open_mm, abs=1.0)
    assert d[turn] == pytest.approx(min_mm, abs=1.5)
    assert d[-1] == pytest.approx(closed_mm, abs=1.0)


def test_unknown_hand_name_error_lists_the_known_hands():
    with pytest.raises(ValueError, match="known hand models: fdh6, inspire"):
        get_hand_model("shadow")


@pytest.mark.parametrize("shape", [(7,), (3, 5), (11,)])
def test_wrong_last_dimension_is_rejected_with_the_expected_shape(shape):
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        get_hand_model("fdh6").aperture(np.zeros(shape))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_hand_joints_are_rejected(bad):
    q = np.zeros((2, 6))
    q[1, 3] = bad
    with pytest.raises(ValueError, match="NaN or Inf"):
        get_hand_model("inspire").fingertips(q)


def test_signed_aperture_falls_monotonically_where_the_unsigned_one_stalls():
    """Thumb bent under the palm, fingers closing from open to 0.6 (the scripted top pinch)."""
    hand = get_hand_model("fdh6")
    fingers = np.linspace(-1, 0.6, 40)
    a = np.stack([fingers] * 4 + [np.ones_like(fingers), np.ones_like(fingers)], -1)
    q = hand.normalized_to_joints(a)
    signed, unsigned = hand.aperture(q, "signed"), hand.aperture(q, "unsigned")
    assert np.all(np.diff(signed) < 0) and signed[0] - signed[-1] > 0.1
    assert unsigned.max() - unsigned.min() < 0.007  # d_v barely moves: no timing signal in it


def test_signed_aperture_is_the_projection_on_the_open_hand_axis():
    hand = get_hand_model("inspire")
    q = hand.normalized_to_joints(np.random.default_rng(3).uniform(-1, 1, (20, 6)))
    tips = hand.fingertips(q)
    expected = (tips[:, 1:].mean(axis=1) - tips[:, 0]) @ hand.opening_axis
    np.testing.assert_allclose(hand.aperture(q, "signed"), expected, atol=1e-12)
    open_q = hand.normalized_to_joints(np.array([-1, -1, -1, -1, -1, 1.0]))
    assert hand.aperture(open_q, "signed") == pytest.approx(hand.aperture(open_q), abs=1e-9)


def test_unknown_aperture_kind_is_rejected():
    with pytest.raises(ValueError, match="aperture kind"):
        get_hand_model("fdh6").aperture(np.zeros(6), "absolute")


@pytest.mark.parametrize("name", ["fdh6", "inspire"])
def test_the_shipped_kinematic_mjcf_is_robosuites_hand_with_the_same_fingertip_fk(name):
    """γ runs without robosuite on a kinematics-only copy of its hand MJCF; the copy must stay what
    `kinematic_mjcf` makes of robosuite's file, and give the same fingertips as the file with its meshes."""
    from lerobot_index.intent.hand_models import (
        HAND_SPECS,
        KINEMATIC_MJCF_DIR,
        HandModel,
        kinematic_mjcf,
        robosuite_grippers_dir,
    )

    spec = HAND_SPECS[name]
    original = (robosuite_grippers_dir() / spec.mjcf_file).read_text()
    shipped = (KINEMATIC_MJCF_DIR / spec.mjcf_file).read_text()
    assert shipped == kinematic_mjcf(original), "regenerate lerobot_index/intent/mjcf/ with kinematic_mjcf"
    with_meshes = HandModel(spec, robosuite_grippers_dir())
    hand = get_hand_model(name)
    assert hand.mjcf_path.parent == KINEMATIC_MJCF_DIR
    q = hand.normalized_to_joints(np.random.default_rng(0).uniform(-1, 1, (64, 6)))
    np.testing.assert_allclose(hand.fingertips(q), with_meshes.fingertips(q), atol=1e-12)
    np.testing.assert_array_equal(hand.joint_limits, with_meshes.joint_limits)
