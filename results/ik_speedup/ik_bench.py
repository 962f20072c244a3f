"""Old (np.r_, damping built per iteration) against new ArmIK.solve on 200 random hammer targets:
times and bitwise equality. Run from the repository root: PYTHONPATH=. python results/ik_speedup/ik_bench.py"""
import time, numpy as np, mujoco
from tdrl_suite import tasks
from tdrl_suite.expert import placement
from tdrl_suite.expert.placement import yaw_matrix, NUM_PLACEMENT_JOINTS, _ROTATION_WEIGHT

def old_solve(self, position, yaw=0.0, initial=None, iterations=50):
    data = self._data
    q = np.zeros(NUM_PLACEMENT_JOINTS) if initial is None else np.array(initial, float)
    target_rotation = yaw_matrix(yaw) @ self._initial_rotation
    jac_pos, jac_rot = np.zeros((3, self._model.nv)), np.zeros((3, self._model.nv))
    quat, rot_error = np.zeros(4), np.zeros(3)
    for _ in range(iterations):
        data.qpos[self._qpos_adr] = q
        mujoco.mj_kinematics(self._model, data)
        mujoco.mj_comPos(self._model, data)
        pos_error = position - data.site_xpos[self._site]
        mujoco.mju_mat2Quat(quat, (target_rotation @ data.site_xmat[self._site].reshape(3, 3).T).ravel())
        mujoco.mju_quat2Vel(rot_error, quat, 1.0)
        error = np.r_[pos_error, _ROTATION_WEIGHT * rot_error]
        if np.linalg.norm(error) < 1e-5:
            break
        mujoco.mj_jacSite(self._model, data, jac_pos, jac_rot, self._site)
        jac = np.r_[jac_pos[:, self._dof_adr], _ROTATION_WEIGHT * jac_rot[:, self._dof_adr]]
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), error)
        q = np.clip(q + step, self._range[:, 0], self._range[:, 1])
    return q

env = tasks.load("relocate_hammer", seed=0)
env.reset()
ik = placement.ArmIK(env.physics, env.task.hand)
rng = np.random.default_rng(0)
targets = [(ik.initial_site_position + rng.uniform(-0.15, 0.15, 3), rng.uniform(-1, 0.8)) for _ in range(200)]
for rep in range(3):
    t0 = time.perf_counter(); a = [old_solve(ik, p, y) for p, y in targets]; t1 = time.perf_counter()
    b = [ik.solve(p, y) for p, y in targets]; t2 = time.perf_counter()
    print(f"old {t1-t0:.3f}s new {t2-t1:.3f}s ratio new/old {(t2-t1)/(t1-t0):.3f} bitwise equal {all(np.array_equal(x, y) for x, y in zip(a, b))}")
