# Thesis 4.6.2, Test 2: the baseline of [14] on branch 2 (planning/baseline.py): a Cartesian path
# at 30 mm/s by inverse kinematics, the parallel robot's offset motion (a 15 deg turn of the
# mandrel about the roller's y axis, blended in over 2 s) started when joint 5 reaches 119 deg,
# the serial robot's compensation computed from the moving mandrel. Same cell, lead-in, trigger
# and controllers as Test 1 (layup_test1.yaml); the branch-2 motion lasts 6.0 s.
extends: layup_test1.yaml
name: layup_test2
description: Test 2 (thesis 4.6.2), baseline of [14] on branch 2, Table 4.3
time: {stop: 15 s}

units:
  lead: {options: {plan: baseline}}
  follow: {options: {plan: baseline}}
  target: {options: {plan: baseline}}
