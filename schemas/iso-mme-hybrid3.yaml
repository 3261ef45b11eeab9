# yaml-language-server: $schema=../injurycli/data/character.schema.json
#
# A Hybrid III 50M in an ISO-MME test folder (ISO/TS 13499): each component is a
# channel file named by its channel code (position 1 test object, 2 seat position,
# 3-6 location HEAD/CHST/PELV, 13-14 AC acceleration, 15 direction, 16 filter class:
# P prefiltered raw data). Accelerations in g, as the channel files' Unit lines say.
# The neck's load-cell channels (11NECKUP00H3FOXP, FOZP, MOYP) are read but not mapped:
# the paper's neck measures need the neck axis in a frame the log does not give.
name: iso-mme-hybrid3
description: Hybrid III 50M driver in an ISO-MME test folder (head, chest, pelvis accelerations, 10 kHz)
units: {time: s, acceleration: g, force: N, mass: kg}
acceleration: proper
quaternion: wxyz
missing_roles: unavailable   # a test without some of these channels scores what it has
segments:
  head:   {body: head, columns: {acceleration: [11HEAD0000H3ACXP, 11HEAD0000H3ACYP, 11HEAD0000H3ACZP]}}
  chest:  {body: chest, columns: {acceleration: [11CHST0000H3ACXP, 11CHST0000H3ACYP, 11CHST0000H3ACZP]}}
  pelvis: {body: pelvis, columns: {acceleration: [11PELV0000H3ACXP, 11PELV0000H3ACYP, 11PELV0000H3ACZP]}}
