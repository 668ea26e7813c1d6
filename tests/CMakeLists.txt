include(GoogleTest)

function(tracetwin_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main tracetwin_warnings)
  target_compile_definitions(${name} PRIVATE
    TRACETWIN_SOURCE_DIR="${TRACETWIN_SOURCE_DIR}"
    TRACETWIN_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

tracetwin_test(test_hal test_config.cpp test_registry.cpp test_types.cpp)
target_link_libraries(test_hal PRIVATE tracetwin_hal)

tracetwin_test(test_core_params test_core_params.cpp)
target_link_libraries(test_core_params PRIVATE tracetwin_core)

tracetwin_test(test_render test_render.cpp)
target_link_libraries(test_render PRIVATE tracetwin_sim mujoco::mujoco)

# The command line, as a user runs it.
add_test(NAME cli_help COMMAND tracetwin --help)
set_tests_properties(cli_help PROPERTIES PASS_REGULAR_EXPRESSION "check +validate a scenario")
# COMMAND --help: that command's options and what it does, exit 0.
function(cli_test name rc expect)
  string(REPLACE ";" "|" args "${ARGN}")
  add_test(NAME cli_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin> "-DARGS_PIPE=${args}"
                   -DEXPECT_RC=${rc} "-DEXPECT_OUT=${expect}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
endfunction()
cli_test(run_help 0 "tracetwin run --replay DIR" run --help)
cli_test(sweep_help 0 "tracetwin sweep merge --db OUT" sweep --help)
cli_test(calibrate_robot_help 0 "--poses" calibrate robot --help)
# An option a command does not use is refused, naming it; so is a command it does not know.
cli_test(refuses_unused_out 2 "not expected: --out" calibrate pen --out x.yaml)
cli_test(refuses_unused_seconds 2 "not expected: --seconds" probe robot --seconds 3)
cli_test(refuses_two_formats 2 "--json excludes --markdown" params --json --markdown)
cli_test(needs_a_device 2 "probe needs one of: robot, camera, tracker" probe)
cli_test(unknown_command 2 "unknown command 'frob'" frob)
add_test(NAME cli_version COMMAND tracetwin --version)
set_tests_properties(cli_version PROPERTIES PASS_REGULAR_EXPRESSION "^tracetwin [0-9]+\\.[0-9]+")
add_test(NAME cli_check_default COMMAND tracetwin check scenarios/default.yaml
         WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
set_tests_properties(cli_check_default PROPERTIES PASS_REGULAR_EXPRESSION "^ok")
add_test(NAME cli_check_valid COMMAND tracetwin check ${CMAKE_CURRENT_SOURCE_DIR}/data/valid.yaml)
set_tests_properties(cli_check_valid PROPERTIES PASS_REGULAR_EXPRESSION "^ok")
# A misspelled key: exit 2, naming the file, the line (13) and the key.
add_test(NAME cli_check_misspelled
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=check\;${CMAKE_CURRENT_SOURCE_DIR}/data/misspelled.yaml
                 -DEXPECT_RC=2 -DEXPECT_OUT=misspelled.yaml:14:3: pipeline.resampel_mm: unknown key
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli_check_bad_override
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=check\;${CMAKE_CURRENT_SOURCE_DIR}/data/valid.yaml\;--set\;pipeline.resample_mm=abc
                 -DEXPECT_RC=2 -DEXPECT_OUT=--set: pipeline.resample_mm: expected a number
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# A second pipeline: section is an error naming both lines (yaml-cpp would keep one silently).
add_test(NAME cli_check_duplicate_section
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=check\;${CMAKE_CURRENT_SOURCE_DIR}/data/duplicate_section.yaml
                 -DEXPECT_RC=2 -DEXPECT_OUT=duplicate_section.yaml:15:1: pipeline: duplicate key: already given on line 13
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# A given path 1e9 mm long: check refuses it (run exhausted memory) ...
add_test(NAME cli_check_far_given_path
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 "-DARGS_PIPE=check|${TRACETWIN_SOURCE_DIR}/scenarios/two_segment_test_path.yaml|--set|calibration.given_path.waypoints=[{xyz_mm: [0,0,100]}, {xyz_mm: [1e9,0,100]}]"
                 -DEXPECT_RC=2 "-DEXPECT_OUT=more than 100000 targets"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# ... and a waypoint beyond the arm's reach where the cell places the work body.
add_test(NAME cli_check_given_path_out_of_reach
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 "-DARGS_PIPE=check|${TRACETWIN_SOURCE_DIR}/scenarios/two_segment_test_path.yaml|--set|calibration.given_path.waypoints=[{xyz_mm: [0,0,100]}, {xyz_mm: [1500,0,100]}]"
                 -DEXPECT_RC=2 "-DEXPECT_OUT=waypoint 1 cannot be reached where the cell places the work body: beyond reach"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# Numeric options are parsed whole, with the option named.
function(strict_option_test name expect)
  string(REPLACE ";" "|" args "${ARGN}")
  add_test(NAME cli_strict_option_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin> "-DARGS_PIPE=${args}"
                   -DEXPECT_RC=2 "-DEXPECT_OUT=${expect}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
endfunction()
strict_option_test(seed "--seed: expected a whole number, got '12abc'" run --seed 12abc)
strict_option_test(seconds "--seconds: expected a number, got 'abc'" probe tracker --seconds abc)
strict_option_test(poses "--poses: expected a whole number, got '1e11'" calibrate robot --poses 1e11)
strict_option_test(speed "--speed: expected a number, got 'nan'" serve natnet --speed nan)
strict_option_test(port "--port: expected a whole number, got 'abc'" serve natnet --port abc)
# The main job on the default scenario: completes, writes the report, same seed = same metrics.
add_test(NAME scenario_default_runs_and_repeats
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/scenario_default -DEXPECT_PASS=1
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/scenario_run.cmake)
# The rest of the library: each completes, writes its report and meets its bounds (exit 0).
foreach(scenario occluded_teaching moved_workpiece two_segment_test_path flat_bump cube_corner
                 cylinder_arc freeform_edge)
  add_test(NAME scenario_${scenario}_passes
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                   -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/${scenario}.yaml
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/scenario_${scenario} -DONCE=1
                   -DEXPECT_PASS=1 -P ${CMAKE_CURRENT_SOURCE_DIR}/scenario_run.cmake)
endforeach()
# Not only at the seed the scenarios were written with: two of them at three more seeds (other
# hands, device noise and cell errors; executed corrected max 0.40-0.64 mm there, bound 1.0).
foreach(scenario default occluded_teaching)
  foreach(seed 1 2 3)
    add_test(NAME scenario_${scenario}_seed${seed}_passes
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                     -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/${scenario}.yaml -DSEED=${seed}
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/scenario_${scenario}_seed${seed} -DONCE=1
                     -DEXPECT_PASS=1 -P ${CMAKE_CURRENT_SOURCE_DIR}/scenario_run.cmake)
  endforeach()
endforeach()
# A bad value and a missing workpiece file: exit 2 naming the cause, before anything runs.
add_test(NAME cli_run_bad_value
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=run\;${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml\;--set\;pipeline.scan.standoff_mm=-5\;--out\;${CMAKE_CURRENT_BINARY_DIR}/bad
                 -DEXPECT_RC=2 -DEXPECT_OUT=pipeline.scan.standoff_mm
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# An unreachable path (the work object moved out of the arm's reach) and a scan with no point
# near the path (the Kinect 0.35 m from the workpiece sees only the far table): exit 2 naming
# the stage and the cause, after a report that says so.
add_test(NAME cli_run_unreachable
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=run\;${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml\;--set\;cell.work_pose.xyz_mm=[1400,0,300]\;--out\;${CMAKE_CURRENT_BINARY_DIR}/unreachable
                 -DEXPECT_RC=2 -DEXPECT_OUT=cannot be reached
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# The cube placed where the tool calibration's motion to its cone passes: the scanner on the
# flange runs into it, and the error says what blocks the arm (was: "did not settle").
add_test(NAME cli_run_blocked_arm
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=run\;${TRACETWIN_SOURCE_DIR}/scenarios/cube_corner.yaml\;--set\;cell.work_pose.xyz_mm=[607.4,-135.6,300]\;--set\;cell.work_pose.rpy_deg=[0,0,140.6]\;--out\;${CMAKE_CURRENT_BINARY_DIR}/blocked_arm
                 "-DEXPECT_RC=2" "-DEXPECT_OUT=the arm is blocked: scanner touches workpiece/wp_body"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli_run_no_scan_points
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=run\;${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml\;--set\;pipeline.scan.standoff_mm=350\;--out\;${CMAKE_CURRENT_BINARY_DIR}/no_scan_points
                 -DEXPECT_RC=2 -DEXPECT_OUT=no scan point lies within
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli_run_missing_workpiece
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=run\;${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml\;--set\;cell.workpiece=nothere.xml\;--out\;${CMAKE_CURRENT_BINARY_DIR}/bad
                 -DEXPECT_RC=2 -DEXPECT_OUT=cell.workpiece
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)

tracetwin_test(test_path test_kalman.cpp test_path.cpp)
target_link_libraries(test_path PRIVATE tracetwin_core)

tracetwin_test(test_robot test_robot.cpp)
target_link_libraries(test_robot PRIVATE tracetwin_sim tracetwin_core mujoco::mujoco)
add_test(NAME cli_check_unknown_task
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DARGS=check\;${CMAKE_CURRENT_SOURCE_DIR}/data/valid.yaml\;--set\;cell.task=top_edge
                 -DEXPECT_RC=2 -DEXPECT_OUT=has no task curve 'top_edge'
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli_probe_robot COMMAND tracetwin probe robot scenarios/default.yaml --json
         WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
set_tests_properties(cli_probe_robot PROPERTIES PASS_REGULAR_EXPRESSION
  "\"joint_names\": \\[\"S\", \"L\", \"E\", \"U\", \"R\", \"B\", \"T\"\\].*\"ik_success_fraction\".*\"realtime_factor\"")

tracetwin_test(test_kinect test_kinect.cpp)
target_link_libraries(test_kinect PRIVATE tracetwin_sim tracetwin_core)

tracetwin_test(test_hand_eye test_hand_eye.cpp)
target_link_libraries(test_hand_eye PRIVATE tracetwin_sim tracetwin_core)

tracetwin_test(test_tracker test_tracker.cpp)
target_link_libraries(test_tracker PRIVATE tracetwin_sim tracetwin_core mujoco::mujoco)
tracetwin_test(test_mixed_tracker test_mixed_tracker.cpp)
target_link_libraries(test_mixed_tracker PRIVATE tracetwin_sim)
add_test(NAME cli_probe_camera COMMAND tracetwin probe camera scenarios/default.yaml --json
         --out ${CMAKE_CURRENT_BINARY_DIR}/probe_camera
         WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
set_tests_properties(cli_probe_camera PROPERTIES PASS_REGULAR_EXPRESSION
  "\"width\": 640.*\"captures_per_second\".*\"valid_fraction\".*\"median_depth_m\".*depth_mm.png")
add_test(NAME cli_probe_tracker COMMAND tracetwin probe tracker scenarios/default.yaml --json
         --seconds 1 --static WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
set_tests_properties(cli_probe_tracker PROPERTIES PASS_REGULAR_EXPRESSION
  "\"rate_hz\": 120.*\"realtime_factor\".*\"name\": \"pen\", \"frames\": 120, \"valid_fraction\": 1")
add_test(NAME cli_calibrate_pen COMMAND tracetwin calibrate pen scenarios/default.yaml
         WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
# The real tip is off its drawing (cell.errors.pen_tip_sigma): the pivot finds it within 0.2 mm
# (the noise's < 0.1 mm and the tracker's scale error over the 150 mm lever: calibrations.cmake).
set_tests_properties(cli_calibrate_pen PROPERTIES PASS_REGULAR_EXPRESSION
  "\"tip_error_mm\": 0\\.[01][0-9]")

tracetwin_test(test_execution test_execution.cpp)
target_link_libraries(test_execution PRIVATE tracetwin_sim tracetwin_core)
add_test(NAME cli_calibrate_robot COMMAND tracetwin calibrate robot scenarios/default.yaml
         --poses 12 --out ${CMAKE_CURRENT_BINARY_DIR}/calibrate_robot/robot_calibration.yaml
         WORKING_DIRECTORY ${TRACETWIN_SOURCE_DIR})
set_tests_properties(cli_calibrate_robot PROPERTIES PASS_REGULAR_EXPRESSION
  "tracker_base:.*quat_wxyz.*rms_position_mm: 0\\.[0-9]+.*measured 12")

tracetwin_test(test_cloud test_cloud.cpp)
target_link_libraries(test_cloud PRIVATE tracetwin_core)

# core's internal neighbour search against PCL's (its header is private to core/src).
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCL_KDTREE REQUIRED IMPORTED_TARGET pcl_common pcl_kdtree)
tracetwin_test(test_point_index test_point_index.cpp)
target_include_directories(test_point_index PRIVATE ${TRACETWIN_SOURCE_DIR}/core/src)
target_link_libraries(test_point_index PRIVATE tracetwin_core PkgConfig::PCL_KDTREE)

tracetwin_test(test_fusion test_fusion.cpp)
target_link_libraries(test_fusion PRIVATE tracetwin_core)

tracetwin_test(test_scanning test_scanning.cpp)
target_link_libraries(test_scanning PRIVATE tracetwin_core)

tracetwin_test(test_natnet test_natnet.cpp)
target_link_libraries(test_natnet PRIVATE tracetwin_drivers tracetwin_sim)
# The NatNet decoder under AddressSanitizer, briefly (a fixed seed: the same inputs each run).
# The fuzz targets (ASan + UBSan), a bounded number of seeded inputs each (a few seconds).
add_test(NAME fuzz_natnet_brief COMMAND fuzz_natnet --iterations 50000 --seed 1)
add_test(NAME fuzz_simple_message_brief COMMAND fuzz_simple_message --iterations 100000 --seed 1)
add_test(NAME fuzz_recording_brief COMMAND fuzz_recording --iterations 20000 --seed 1)
add_test(NAME fuzz_scenario_brief COMMAND fuzz_scenario --iterations 5000 --seed 1
         ${TRACETWIN_SOURCE_DIR}/scenarios ${CMAKE_CURRENT_SOURCE_DIR}/data)
set_tests_properties(fuzz_natnet_brief fuzz_simple_message_brief fuzz_recording_brief
                     fuzz_scenario_brief PROPERTIES PASS_REGULAR_EXPRESSION "no crash")

tracetwin_test(test_training test_training.cpp)
target_link_libraries(test_training PRIVATE tracetwin_cli)
tracetwin_test(test_report test_report.cpp)
target_link_libraries(test_report PRIVATE tracetwin_cli)

find_package(Boost 1.74 REQUIRED)  # the test talks to the ui server with a Beast client
tracetwin_test(test_ui_server test_ui_server.cpp)
target_link_libraries(test_ui_server PRIVATE tracetwin_cli Boost::headers)

tracetwin_test(test_motoros test_motoros.cpp)
target_link_libraries(test_motoros PRIVATE tracetwin_cli)

# The freenect driver on fakenect: the dump (the twin), then the replay in a process whose
# libfreenect is fakenect's (the path Debian's libfreenect0.5 installs it at).
find_path(TRACETWIN_FAKENECT_DIR libfreenect.so.0.5
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/fakenect NO_DEFAULT_PATH)
if(NOT TRACETWIN_FAKENECT_DIR)
  message(FATAL_ERROR "fakenect's libfreenect.so.0.5 not found: run tools/bootstrap")
endif()
add_executable(test_fakenect test_fakenect.cpp)
target_link_libraries(test_fakenect PRIVATE GTest::gtest_main tracetwin_cli tracetwin_warnings)
target_compile_definitions(test_fakenect PRIVATE TRACETWIN_SOURCE_DIR="${TRACETWIN_SOURCE_DIR}"
                           TRACETWIN_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_test(NAME fakenect_dump COMMAND test_fakenect --gtest_filter=Fakenect.Dump)
add_test(NAME fakenect_replay COMMAND test_fakenect --gtest_filter=Fakenect.Replay*)
set_tests_properties(fakenect_dump PROPERTIES FIXTURES_SETUP fakenect)
set_tests_properties(fakenect_replay PROPERTIES FIXTURES_REQUIRED fakenect ENVIRONMENT
  "LD_LIBRARY_PATH=${TRACETWIN_FAKENECT_DIR};FAKENECT_PATH=${CMAKE_CURRENT_BINARY_DIR}/fakenect_dump")
add_test(NAME params_doc_is_current
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DDOC=${TRACETWIN_SOURCE_DIR}/docs/parameters.md
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/params_doc.cmake)
# End to end: the three real drivers against the emulators, compared with the twin's run.
add_test(NAME e2e_real_drivers_over_loopback
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e_loopback.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/e2e_loopback
                 ${TRACETWIN_FAKENECT_DIR})
set_tests_properties(e2e_real_drivers_over_loopback PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
# Sweeps: a crashed run is a row, a killed sweep resumes without duplicates, shards merge to
# the whole.
add_test(NAME sweep_crash_resume_shards
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(sweep_crash_resume_shards PROPERTIES TIMEOUT 600)
# Operator training headless: a noisier simulated hand scores strictly worse, the same seed alike.
add_test(NAME score_gets_worse_with_a_noisier_hand
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/score.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(score_gets_worse_with_a_noisier_hand PROPERTIES TIMEOUT 600)
# Training with the real pen: the pen and work from NatNet (the emulator), the rest the twin's;
# the twin's work placed at the tracked one, a recorded attempt replayed, a stopped tracker exit 2.
add_test(NAME score_with_the_real_pen_over_natnet
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/real_pen.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(score_with_the_real_pen_over_natnet PROPERTIES TIMEOUT 300)
# Two draws of the generated family (scenarios/families/table.yaml) within their bounds, one of
# them only with a view added on a stretch the first scans left unseen.
add_test(NAME family_subset_within_bounds
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/family_subset.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(family_subset_within_bounds PROPERTIES TIMEOUT 600)
# tracetwin generate: a family of placements, each file valid, within its ranges, reproducible.
add_test(NAME generate_a_family_of_placements
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/generate.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
# tracetwin ui in Debian's Chromium, headless (puppeteer-core from tools/ui's npm packages):
# a guided run through the page's buttons = tracetwin run; refusals; a training attempt scored.
find_program(TRACETWIN_CHROMIUM chromium)
find_program(TRACETWIN_NODE node)
if(NOT TRACETWIN_CHROMIUM OR NOT TRACETWIN_NODE)
  message(FATAL_ERROR "chromium or node not found: run tools/bootstrap")
endif()
add_test(NAME ui_in_a_real_browser
         COMMAND ${TRACETWIN_NODE} ${TRACETWIN_SOURCE_DIR}/tools/ui/test/ui_browser.mjs
                 $<TARGET_FILE:tracetwin> ${TRACETWIN_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/ui_browser ${TRACETWIN_CHROMIUM}
                 ${TRACETWIN_FAKENECT_DIR})
set_tests_properties(ui_in_a_real_browser PROPERTIES TIMEOUT 900)
# The ui refuses what it cannot serve before it listens, naming the option.
foreach(bad "trainee_is_a_plain_name|default.yaml|--train|--trainee|../x|=--trainee '../x': 1-40 letters"
            "training_needs_the_twin|hardware/real_cell.yaml|--train|=is not a twin scenario"
            "bind_is_an_address|default.yaml|--bind|nonsense|=--bind nonsense: not an IP address")
  string(FIND "${bad}" "|=" at)
  string(SUBSTRING "${bad}" 0 ${at} args)
  math(EXPR from "${at} + 2")
  string(SUBSTRING "${bad}" ${from} -1 expected)
  string(REPLACE "|" ";" parts "${args}")
  list(POP_FRONT parts name scenario)
  string(REPLACE ";" "|" rest "${parts}")
  if(rest)
    set(rest "|${rest}")
  endif()
  add_test(NAME cli_ui_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                   "-DARGS_PIPE=ui|${TRACETWIN_SOURCE_DIR}/scenarios/${scenario}${rest}|--port|0"
                   -DEXPECT_RC=2 "-DEXPECT_OUT=${expected}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
endforeach()
# Tuning: an NLopt search whose evaluations are sweep rows, its best set an overlay.
add_test(NAME tune_two_parameters
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tune.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(tune_two_parameters PROPERTIES TIMEOUT 600)
# The same sweep on a private single-node Slurm (started by the test, as root, on loopback):
# an sbatch array job of 4 shards and the merge job that depends on it.
add_test(NAME sweep_on_a_private_slurm
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep.sh $<TARGET_FILE:tracetwin>
                 ${TRACETWIN_SOURCE_DIR})
set_tests_properties(sweep_on_a_private_slurm PROPERTIES TIMEOUT 600)
# Bad sweep specs exit 2 naming the cause, before anything runs.
foreach(bad "unknown_key|sweep_unknown_key.yaml:3:1: seed: unknown key"
            "empty_grid|grid.pipeline.fusion.alpha: has no values"
            "no_such_parameter|pipeline.fusion.alfa: unknown key 'alfa'"
            "own_seeds_and_seeds|own_seeds: each scenario at its own seed: give no seeds")
  string(REPLACE "|" ";" parts "${bad}")
  list(GET parts 0 name)
  list(GET parts 1 expected)
  add_test(NAME cli_sweep_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                   "-DARGS_PIPE=sweep|${CMAKE_CURRENT_SOURCE_DIR}/data/sweep_${name}.yaml|--db|${CMAKE_CURRENT_BINARY_DIR}/sweep_${name}.sqlite"
                   -DEXPECT_RC=2 "-DEXPECT_OUT=${expected}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
endforeach()
# The shipped tune spec reads (and is a tune spec: sweep refuses it, naming tune).
add_test(NAME cli_sweep_refuses_a_tune_spec
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 "-DARGS_PIPE=sweep|${TRACETWIN_SOURCE_DIR}/scenarios/sweeps/tune_fusion.yaml"
                 -DEXPECT_RC=2 "-DEXPECT_OUT=a tune spec: run it with tracetwin tune"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli_sweep_shard_beyond_count
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 "-DARGS_PIPE=sweep|${CMAKE_CURRENT_SOURCE_DIR}/data/sweep_small.yaml|--shard|3/2"
                 -DEXPECT_RC=2 "-DEXPECT_OUT=--shard 3/2: K must be within 1..2"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# Record and replay: the replay reproduces the recorded run's metrics exactly.
add_test(NAME record_replay_reproduces_the_run
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/record_replay
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/record_replay.cmake)
# The run's calibrations recover a pen tip and a TCP 1 mm off and a Kinect mount rolled 0.5°;
# with the drawings' values instead the bounds are missed.
add_test(NAME run_calibrates_the_cell
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/calibrations
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/calibrations.cmake)
# One cell calibration file from `calibrate all`, read back by a run.
add_test(NAME calibrate_all_and_read_back
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin>
                 -DSCENARIO=${TRACETWIN_SOURCE_DIR}/scenarios/default.yaml
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/cell_calibration
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cell_calibration.cmake)
# No false pass: an unreachable controller, stale outputs, a name that is a path.
add_test(NAME run_never_a_false_pass
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tracetwin> -DSRC=${TRACETWIN_SOURCE_DIR}
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/false_pass
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/false_pass.cmake)
# The hardware configs validate without any device.
foreach(cfg real_cell loopback)
  add_test(NAME cli_check_hardware_${cfg}
           COMMAND tracetwin check ${TRACETWIN_SOURCE_DIR}/scenarios/hardware/${cfg}.yaml)
  set_tests_properties(cli_check_hardware_${cfg} PROPERTIES PASS_REGULAR_EXPRESSION "^ok")
endforeach()
