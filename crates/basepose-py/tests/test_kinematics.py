"""Serial chains, forward kinematics and the base pose, against numpy products of the DH
matrices and finite differences."""

import numpy as np
import pytest

import basepose as bp

UR5_DH = [  # (a, alpha, d): Universal Robots' published classic DH parameters (m)
    (0.0, np.pi / 2, 0.089159),
    (-0.425, 0.0, 0.0),
    (-0.39225, 0.0, 0.0),
    (0.0, np.pi / 2, 0.10915),
    (0.0, -np.pi / 2, 0.09465),
    (0.0, 0.0, 0.0823),
]


def dh_classic(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def numpy_fk(q):
    H = np.eye(4)
    for (a, alpha, d), qi in zip(UR5_DH, q):
        H = H @ dh_classic(a, alpha, d, qi)
    return H


def ur5_dh_chain():
    return bp.SerialChain.from_dh([dict(a=a, alpha=al, d=d, theta=0.0) for a, al, d in UR5_DH])


def test_dh_chain_matches_numpy_and_batch():
    chain = ur5_dh_chain()
    assert chain.dof == 6
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (200, 6))
    batch = chain.fk_batch(Q)
    assert batch.shape == (200, 4, 4)
    for q, H in zip(Q[:20], batch[:20]):
        np.testing.assert_allclose(chain.fk(q), numpy_fk(q), atol=1e-12)
        np.testing.assert_allclose(H, numpy_fk(q), atol=1e-12)


def test_urdf_example_matches_dh_up_to_the_mount():
    robot = bp.example_robot("ur5")
    chain = robot["chain"]
    assert chain.dof == 6
    dh = ur5_dh_chain()
    rng = np.random.default_rng(1)
    q0 = np.zeros(6)
    mount = chain.fk(q0) @ np.linalg.inv(dh.fk(q0))
    for q in rng.uniform(-np.pi, np.pi, (50, 6)):
        np.testing.assert_allclose(chain.fk(q), mount @ dh.fk(q), atol=1e-12)
    H = robot["hand_from_camera"]
    assert H.shape == (4, 4)
    youbot = bp.example_robot("youbot")
    assert youbot["chain"].dof == 5
    with pytest.raises(bp.BaseposeError, match="name"):
        bp.example_robot("pr2")


def test_jacobian_matches_finite_differences():
    chain = ur5_dh_chain()
    q = np.array([0.3, -1.0, 1.2, 0.4, -0.5, 0.9])
    J = chain.jacobian(q)
    H0 = chain.fk(q)
    h = 1e-6
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        Hp, Hm = chain.fk(q + dq), chain.fk(q - dq)
        v = (Hp[:3, 3] - Hm[:3, 3]) / (2 * h)
        dR = (Hp[:3, :3] - Hm[:3, :3]) / (2 * h) @ H0[:3, :3].T
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:3, k], w, atol=1e-6)
        np.testing.assert_allclose(J[3:, k], v, atol=1e-6)


def test_chain_errors():
    urdf = bp.example_robot("youbot")["urdf"]
    with pytest.raises(bp.NotFoundError, match="nope.*links"):
        bp.SerialChain.from_urdf(urdf, "nope", "gripper_palm_link")
    with pytest.raises(bp.ConfigError):
        bp.SerialChain.from_urdf("<robot name='x'><link name='a'/>", "a", "a")
    chain = bp.example_robot("youbot")["chain"]
    with pytest.raises(bp.InvalidInputError, match="5 moving joints"):
        chain.fk(np.zeros(4))
    q = (chain.lower + chain.upper) / 2
    q[1] = chain.upper[1] + 0.1
    with pytest.raises(bp.InvalidInputError, match=chain.joint_names[1]):
        chain.fk(q)
    chain.fk(q, allow_outside_limits=True)  # allowed on request, never clamped
    q[1] = np.nan
    with pytest.raises(bp.InvalidInputError, match="non-finite"):
        chain.fk(q)
    with pytest.raises(bp.InvalidInputError, match=r"Q.*\(N, 5\)"):
        chain.fk_batch(np.zeros((3, 4)))
    with pytest.raises(bp.BaseposeError, match="convention"):
        bp.SerialChain.from_dh([dict(a=0, alpha=0, d=0, theta=0)], convention="weird")
    with pytest.raises(bp.BaseposeError, match="missing key"):
        bp.SerialChain.from_dh([dict(a=0, alpha=0, d=0)])


def planar(x, y, yaw):
    H = np.eye(4)
    H[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    H[:2, 3] = [x, y]
    return H


def test_locate_base_round_trip_and_planar_correction():
    robot = bp.example_robot("youbot")
    chain, hand_from_camera = robot["chain"], robot["hand_from_camera"]
    ref_from_base = planar(1.2, -0.4, 0.7)
    q = (chain.lower + chain.upper) / 2
    base_from_hand = chain.fk(q)
    ref_from_camera = ref_from_base @ base_from_hand @ hand_from_camera
    got = bp.locate_base(ref_from_camera, base_from_hand, hand_from_camera)
    np.testing.assert_allclose(got, ref_from_base, atol=1e-12)
    assert bp.planar_pose(got) == pytest.approx((1.2, -0.4, 0.7))
    # Commanded at (2, 1) heading +y; measured 0.2 further along +y: back up 0.2.
    dx, dy, dyaw = bp.planar_correction(planar(2, 1, np.pi / 2), planar(2, 1.2, np.pi / 2))
    assert (dx, dy, dyaw) == pytest.approx((-0.2, 0.0, 0.0), abs=1e-12)
    with pytest.raises(bp.InvalidInputError, match="camera_pose.*rigid"):
        bp.locate_base(2 * ref_from_camera, base_from_hand, hand_from_camera)
