# Table 4.3 of the thesis: the roller (end-effector) position tracking errors of the serial
# robot in Test 1 (leader-follower, layup_test1.yaml) and Test 2 (baseline of [14],
# layup_test2.yaml), over the branch-2 motion; Fig. 4.12: the errors of both.
extends: layup_test1.yaml
name: layup_tests
description: Table 4.3, Test 1 (leader-follower) vs Test 2 (baseline of [14])
time: {stop: 15 s}

compare:
  variants:
    Test_1: {}
    Test_2:
      units:
        lead: {options: {plan: baseline}}
        follow: {options: {plan: baseline}}
        target: {options: {plan: baseline}}
  tables: [roller_tracking, joint_tracking, pose_tracking]
  plots: [roller_errors]
