# Character schema for the humanoid shipped with PyBullet (pybullet_data/humanoid/humanoid.urdf),
# as logged by injurycli.engines.pybullet.PyBulletRecorder.
#
# Link -> role: the URDF names its links after the joint above them. "neck" is the sphere
# above the neck joint, i.e. the head; "*_hip" are the thighs, "*_knee" the shanks,
# "*_ankle" the feet (boxes), "*_elbow" the forearms, "*_wrist" the hands (spheres on fixed
# joints); "root" is the pelvis (the URDF's "base" is a 0.1 g dummy link under it).
# All 13 segment roles and all 7 joint roles are mapped; the recorder logs each joint's
# forces and its moments about the joint (the child link's frame origin).
#
# Masses are the URDF's (getDynamicsInfo reports them unchanged for any globalScaling).
# Long axes are in each link's centre-of-mass frame, which for this URDF is parallel to its
# link frame: the thigh and shank run along their local -y, from the joint above to the
# joint below; the neck axis is the head's local +y, from the neck joint (and the chest)
# towards the head, and its forward axis (Nij's and BrIC's anterior X) the head's local +x,
# the character's left crossed with up. None of these depends on globalScaling (PyBullet's own examples load this
# model with globalScaling=0.25, about 1.6 m tall).
#
# The model is built y-up. The recorder logs proper accelerations in PyBullet's world frame,
# so "gravity" below is informational: it is the usual z-up set-up (load the humanoid with
# baseOrientation = getQuaternionFromEuler([pi/2, 0, 0])); the log's "gravity" attribute
# holds the engine's actual vector.
name: pybullet-humanoid
description: >-
  PyBullet's pybullet_data humanoid (humanoid/humanoid.urdf), 45 kg, recorded with
  injurycli.engines.pybullet. All 13 segment roles and 7 joint roles are mapped: the
  head is the link named "neck", hands and feet are the "*_wrist" spheres and
  "*_ankle" boxes, the wrists are fixed joints. The model has no separate neck
  segment and no toes; forearms, hands and feet are coarse (one sphere or box each).
units: {time: s, acceleration: m/s^2, force: N, mass: kg, moment: N*m}
acceleration: proper
gravity: [0, 0, -9.80665]
quaternion: xyzw
segments:
  head:        {body: neck, mass: 2.0}
  chest:       {body: chest, mass: 14.0}
  pelvis:      {body: root, mass: 6.0}
  lower_arm_l: {body: left_elbow, mass: 1.0}
  lower_arm_r: {body: right_elbow, mass: 1.0}
  hand_l:      {body: left_wrist, mass: 0.5}
  hand_r:      {body: right_wrist, mass: 0.5}
  upper_leg_l: {body: left_hip, mass: 4.5, long_axis: [0, -1, 0]}
  upper_leg_r: {body: right_hip, mass: 4.5, long_axis: [0, -1, 0]}
  lower_leg_l: {body: left_knee, mass: 3.0, long_axis: [0, -1, 0]}
  lower_leg_r: {body: right_knee, mass: 3.0, long_axis: [0, -1, 0]}
  foot_l:      {body: left_ankle, mass: 1.0}
  foot_r:      {body: right_ankle, mass: 1.0}
joints:
  neck:    {joint: neck, axis: [0, 1, 0], axis_frame: child, forward: [1, 0, 0]}
  wrist_l: {joint: left_wrist}
  wrist_r: {joint: right_wrist}
  ankle_l: {joint: left_ankle}
  ankle_r: {joint: right_ankle}
  knee_l:  {joint: left_knee}
  knee_r:  {joint: right_knee}
