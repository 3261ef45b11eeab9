# Character schema for Gymnasium's Humanoid-v5 (gymnasium/envs/mujoco/assets/humanoid.xml),
# recorded by injurycli.engines.gym.InjuryWrapper (or MujocoRecorder on env.unwrapped).
# Masses (kg) and the bones' long axes (the thigh and shin capsules) are the model's;
# a test checks them against the compiled model.
#
# What this model cannot supply: it has no head body (the head is a sphere on the
# torso), no neck joint and no hands, so D_H, D_NC, D_NT, D_WL and D_WR are not
# available. Its feet are welded to the shins: the ankle forces are the weld's.
# Its 3 ms timestep equals the 3 ms windows of D_C, D_PE and D_FP*: refine the step
# (InjuryWrapper(refine=...)) to score those properly.
name: gym-humanoid
description: Gymnasium Humanoid-v5 (MuJoCo humanoid.xml); no head, neck or hands
units: {time: s, acceleration: m/s^2, force: N, mass: kg}
acceleration: proper
gravity: [0.0, 0.0, -9.81]
quaternion: wxyz
segments:
  chest:       {body: torso}
  pelvis:      {body: pelvis}
  lower_arm_l: {body: left_lower_arm}
  lower_arm_r: {body: right_lower_arm}
  upper_leg_l: {body: left_thigh, mass: 4.751750928806242, long_axis: [0.0, 0.0294, 0.9996]}
  upper_leg_r: {body: right_thigh, mass: 4.751750928806242, long_axis: [0.0, -0.0294, 0.9996]}
  lower_leg_l: {body: left_shin, mass: 2.7556961671836424, long_axis: [0.0, 0.0, 1.0]}
  lower_leg_r: {body: right_shin, mass: 2.7556961671836424, long_axis: [0.0, 0.0, 1.0]}
  foot_l:      {body: left_foot}
  foot_r:      {body: right_foot}
joints:
  ankle_l: {joint: left_ankle}
  ankle_r: {joint: right_ankle}
