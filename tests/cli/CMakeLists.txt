# The lscan command end to end: a twin dataset through `lscan calibrate`, and every bad input of
# the calibration dataset: non-zero exit, a message naming the file / line / field, no output file.
add_test(NAME cli.calibrate_and_bad_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/calibrate_cli_test.sh $<TARGET_FILE:lscan>)
set_tests_properties(cli.calibrate_and_bad_inputs PROPERTIES TIMEOUT 600 LABELS cli)
# lscan scan / lscan config on a short twin recording and every bad input of the scan recording.
add_test(NAME cli.scan_and_bad_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scan_cli_test.sh $<TARGET_FILE:lscan> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.scan_and_bad_inputs PROPERTIES TIMEOUT 600 LABELS cli)
# lscan pose on twin recordings and clouds (absolute and relative errors against truth) and every
# bad input of issue 6 (empty / NaN cloud, truncated / unknown / zero-area / metre model, another
# object: not registered).
add_test(NAME cli.pose_and_bad_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pose_cli_test.sh $<TARGET_FILE:lscan> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.pose_and_bad_inputs PROPERTIES TIMEOUT 600 LABELS cli)
# The twin's scan scenes: simulate model --kind, simulate scan with a belt, a clamp and a sweep
# starting on the part, lscan pose at the truth; nothing but clutter refused; bad scene options.
add_test(NAME cli.scene_scans
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scene_cli_test.sh $<TARGET_FILE:lscan>)
set_tests_properties(cli.scene_scans PROPERTIES TIMEOUT 600 LABELS cli)
# Eye-to-hand through lscan: simulate --mount eye_to_hand, calibrate against truth, and its bad
# inputs (unknown mount, too few distinct rotations, poses of a sensor on the arm, --report).
add_test(NAME cli.eye_to_hand
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/eye_to_hand_cli_test.sh $<TARGET_FILE:lscan>)
set_tests_properties(cli.eye_to_hand PROPERTIES TIMEOUT 600 LABELS cli)
