# End-to-end runs of the funphase tool on real files and on bad input.
set(FP $<TARGET_FILE:funphase>)
set(CHECK ${CMAKE_CURRENT_SOURCE_DIR}/run_and_check.cmake)
set(WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
file(MAKE_DIRECTORY ${WORK})

# funphase_app_test(NAME RC REGEX [LINES n] COMMAND args...): runs bin/funphase with args.
function(funphase_app_test name rc regex)
  cmake_parse_arguments(ARG "" "LINES;FIXTURE_SETUP;FIXTURE_REQUIRED" "COMMAND" ${ARGN})
  set(extra "")
  if(ARG_LINES)
    set(extra -DEXPECT_LINES=${ARG_LINES})
  endif()
  # ';' would split the -D value: arguments travel joined by '|'.
  string(REPLACE ";" "|" command "${FP};${ARG_COMMAND}")
  add_test(NAME app_${name}
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${command}" -DEXPECT_RC=${rc} "-DEXPECT_REGEX=${regex}" ${extra} -P ${CHECK})
  set_tests_properties(app_${name} PROPERTIES LABELS unit TIMEOUT 300
    ENVIRONMENT "FUNPHASE_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/cache")
  if(ARG_FIXTURE_SETUP)
    set_tests_properties(app_${name} PROPERTIES FIXTURES_SETUP ${ARG_FIXTURE_SETUP})
  endif()
  if(ARG_FIXTURE_REQUIRED)
    set_tests_properties(app_${name} PROPERTIES FIXTURES_REQUIRED ${ARG_FIXTURE_REQUIRED})
  endif()
endfunction()

funphase_app_test(info_help 0 "label-pattern" COMMAND info --help)
funphase_app_test(convert_help 0 "--end-frame" COMMAND convert --help)
funphase_app_test(info_synthetic 0 "total: 20 clips" COMMAND info synthetic)
funphase_app_test(info_missing 1 "funphase: error: .*no_such_file\\.bvh" LINES 1 COMMAND info ${WORK}/no_such_file.bvh)

# Bad BVH input, written here at configure time (never committed).
file(WRITE ${WORK}/garbage.bvh "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
funphase_app_test(info_bad_bvh 1 "garbage\\.bvh" LINES 1 COMMAND info ${WORK}/garbage.bvh)
funphase_app_test(convert_bad_bvh 1 "garbage\\.bvh" LINES 1 COMMAND convert ${WORK}/garbage.bvh ${WORK}/never.bvh)
funphase_app_test(convert_missing 1 "no_such_file\\.bvh: no such file" LINES 1
  COMMAND convert ${WORK}/no_such_file.bvh ${WORK}/never.bvh)

set(DOG ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_010_KAN01_002.bvh)
set(BANDAI ${FUNPHASE_SHARED_DATA}/bandai_namco/dataset-1/data/dataset-1_bow_active_001.bvh)
if(EXISTS ${DOG} AND EXISTS ${BANDAI})
  funphase_app_test(info_dog 0 "21 joints" COMMAND info ${DOG})
  funphase_app_test(info_dog_details 0 "fps: 60\nframes: 155\nduration: 2\\.58 s\nlabels: \\(none\\)\nsplit: train"
    COMMAND info ${DOG})
  funphase_app_test(info_dog_contacts 0 "foot joints: [A-Za-z]+.*\ncontacts \\(ground -?[0-9.]+ cm\\): [A-Za-z]+ [0-9.]+%"
    COMMAND info ${DOG})
  funphase_app_test(info_bandai 0 "21 joints, root Hips.*labels: content=bow style=active" COMMAND info ${BANDAI})
  funphase_app_test(info_folder 0 "angry_reference: 23 joints, 60 fps, 4942 frames.*total: 3 clips, 13777 frames"
    COMMAND info ${FUNPHASE_SHARED_DATA}/100style_sample)

  # A real file cut short: the error names it and exits 1.
  file(READ ${DOG} dog_text LIMIT 20000)
  file(WRITE ${WORK}/truncated_dog.bvh "${dog_text}")
  funphase_app_test(info_truncated 1 "truncated_dog\\.bvh" LINES 1 COMMAND info ${WORK}/truncated_dog.bvh)

  funphase_app_test(convert_dog 0 "wrote .*dog_30fps\\.bvh: 30 frames at 30 fps, 21 joints" FIXTURE_SETUP dog_30fps
    COMMAND convert ${DOG} ${WORK}/dog_30fps.bvh --fps 30 --start-frame 10 --end-frame 70)
  funphase_app_test(info_converted 0 "fps: 30\nframes: 30\n" FIXTURE_REQUIRED dog_30fps
    COMMAND info ${WORK}/dog_30fps.bvh)
  # convert keeps the input's hierarchy: Bandai Namco's static joint_Root stays
  # (22 joints; training folds it into Hips, a file tool must not).
  funphase_app_test(convert_bandai 0 "wrote .*: 128 frames at 30 fps, 22 joints"
    COMMAND convert ${BANDAI} ${WORK}/bandai_copy.bvh)
  funphase_app_test(bvh_limit_flag 1 "exceeds the limit of 100 \\(limit max_frames\\)" LINES 1
    COMMAND --bvh-max-frames 100 info ${BANDAI})
  funphase_app_test(convert_bad_range 1 "frame range \\[100, 50\\)" LINES 1
    COMMAND convert ${DOG} ${WORK}/never.bvh --start-frame 100 --end-frame 50)
  funphase_app_test(convert_range_past_end 1 "155 frames" LINES 1
    COMMAND convert ${DOG} ${WORK}/never.bvh --end-frame 1000)
  funphase_app_test(convert_bad_fps 1 "--fps" LINES 1 COMMAND convert ${DOG} ${WORK}/never.bvh --fps -5)
endif()
