# yaml-language-server: $schema=../injurycli/data/character.schema.json
#
# The canonical character: every role is logged under its own name in the
# canonical layout (bodies/<role>/..., joints/<role>/...). Masses come from
# the `mass` attribute of each body's group and long axes from its `long_axis`
# attribute. A role whose body or joint is absent from the log is reported
# not available rather than as an error (missing_roles: unavailable).
name: canonical
description: Canonical layout, roles named as themselves; masses and long axes from the log
units: {time: s, acceleration: m/s^2, force: N, mass: kg, moment: N*m, angular_velocity: rad/s}
acceleration: proper
gravity: [0, 0, -9.80665]
quaternion: wxyz
missing_roles: unavailable
segments:
  head:        {body: head}
  chest:       {body: chest}
  pelvis:      {body: pelvis}
  lower_arm_l: {body: lower_arm_l}
  lower_arm_r: {body: lower_arm_r}
  hand_l:      {body: hand_l}
  hand_r:      {body: hand_r}
  upper_leg_l: {body: upper_leg_l}
  upper_leg_r: {body: upper_leg_r}
  lower_leg_l: {body: lower_leg_l}
  lower_leg_r: {body: lower_leg_r}
  foot_l:      {body: foot_l}
  foot_r:      {body: foot_r}
joints:
  neck:    {joint: neck}
  wrist_l: {joint: wrist_l}
  wrist_r: {joint: wrist_r}
  knee_l:  {joint: knee_l}
  knee_r:  {joint: knee_r}
  ankle_l: {joint: ankle_l}
  ankle_r: {joint: ankle_r}
