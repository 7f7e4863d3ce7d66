# Thesis 4.6.2, Test 1: the leader-follower plan on branch 2 (eqs. 4.2, 4.21-4.24) in the
# cooperative cell of cooperative_layup.yaml; the tables in the layout of Tables 4.1 (serial
# joints), 4.2 (platform pose) and 4.3 (roller position) over the branch-2 motion only: from the
# trigger's instant as this run recorded it (`after: trigger`; 8.345 s in this cell) to the end.
# layup_tests.yaml runs it beside Test 2 (layup_test2.yaml) and writes Table 4.3 with both columns.
extends: cooperative_layup.yaml
name: layup_test1
description: Test 1 (thesis 4.6.2), leader-follower plan on branch 2, Tables 4.1-4.3

metrics:
  joint_tracking: {after: trigger, window: [0 s]}
  pose_tracking: {after: trigger, window: [0 s]}
  roller_tracking: {after: trigger, window: [0 s]}
