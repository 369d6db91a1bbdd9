# Plots, videos and the viewer's command line on the synthetic set (issue 6).
# Each producing command is a fixture; a check then reads the file's header
# (format and pixel size; MP4 through ffprobe, with its frame count).
set(VIZ_CHECK ${PROJECT_SOURCE_DIR}/tests/viz/check_media.cmake)
function(viz_check name fixture file type width height)
  add_test(NAME cli_${name} COMMAND ${CMAKE_COMMAND} -DFILE=${file} -DTYPE=${type} -DWIDTH=${width}
                                    -DHEIGHT=${height} ${ARGN} -P ${VIZ_CHECK})
  set_tests_properties(cli_${name} PROPERTIES LABELS cli FIXTURES_REQUIRED ${fixture} TIMEOUT 60)
endfunction()

cli_test(plot_manifold 0 "jog_manifold_pca.png \\(PC1\\+PC2 explain [0-9]+% of the manifold, [0-9]+% of the raw features; 90 frames\\)"
  SETUP cli_viz_manifold REQUIRES "cli_run;cli_input"
  COMMAND plot-manifold ${OUT}/run ${OUT}/jog.bvh --out ${OUT}/plots --size 1200x900)
viz_check(plot_manifold_png cli_viz_manifold ${OUT}/plots/jog_manifold_pca.png png 1200 900)
viz_check(plot_manifold_phases_png cli_viz_manifold ${OUT}/plots/jog_phases.png png 1200 900)
cli_test(plot_phases 0 "\\(2 channels, 90 frames at 30 fps\\)" SETUP cli_viz_phases REQUIRES "cli_run;cli_input"
  COMMAND plot-phases ${OUT}/run ${OUT}/jog.bvh --channels 0,3 --out ${OUT}/plots/jog_phases_0_3.png --size 1000x700)
viz_check(plot_phases_png cli_viz_phases ${OUT}/plots/jog_phases_0_3.png png 1000 700)
cli_test(plot_phases_bad_channel 1 "--channels: '99' is not a channel of this run \\(0 to 7\\)" REQUIRES "cli_run;cli_input"
  COMMAND plot-phases ${OUT}/run ${OUT}/jog.bvh --channels 0,99 --out ${OUT}/never.png)
cli_test(plot_training 0 "training.png \\([0-9]+ logged steps up to step [0-9]+, [0-9]+ validations\\)"
  SETUP cli_viz_training REQUIRES cli_run
  COMMAND plot-training ${OUT}/run --out ${OUT}/plots/training.png --size 900x600)
viz_check(plot_training_png cli_viz_training ${OUT}/plots/training.png png 900 600)
cli_test(plot_training_no_run 1 "no_such_run: no such run folder or log file" REQUIRES cli_clean
  COMMAND plot-training ${OUT}/no_such_run --out ${OUT}/never.png)
cli_test(plot_bad_size 1 "--size: '12x' is not WIDTHxHEIGHT" REQUIRES cli_run
  COMMAND plot-training ${OUT}/run --out ${OUT}/never.png --size 12x)

# Two motions of different frame rates: jog (3 s at 30 fps) and walk (2 s at
# 60 fps) side by side; 25 fps video of the longest (89/30 s) = 75 frames;
# odd 321-pixel panels are rounded up to 322 for H.264.
cli_test(viz_synth_walk60 0 "stride frequency" SETUP cli_viz_walk60 REQUIRES cli_clean
  COMMAND synth --style walk --seconds 2 --fps 60 --out ${OUT}/walk60.bvh)
cli_test(render_mp4 0 "\\(2 motions, 75 frames at 25 fps, 644x240\\)" SETUP cli_viz_mp4
  REQUIRES "cli_input;cli_viz_walk60"
  COMMAND render ${OUT}/jog.bvh ${OUT}/walk60.bvh --labels "jog 30 fps,walk 60 fps" --fps 25 --size 321x240
          --out ${OUT}/video/pair.mp4)
viz_check(render_mp4_file cli_viz_mp4 ${OUT}/video/pair.mp4 mp4 644 240 -DFRAMES=75)
cli_test(render_gif 0 "\\(1 motion, 30 frames at 10 fps, 200x150\\)" SETUP cli_viz_gif REQUIRES cli_input
  COMMAND render ${OUT}/jog.bvh --fps 10 --size 200x150 --out ${OUT}/video/jog.gif)
viz_check(render_gif_file cli_viz_gif ${OUT}/video/jog.gif gif 200 150)
cli_test(render_bad_type 1 "pair.avi: unknown video type '.avi'" REQUIRES cli_input
  COMMAND render ${OUT}/jog.bvh --out ${OUT}/video/pair.avi)
cli_test(render_missing_file 1 "nothing.bvh: no such file" REQUIRES cli_clean
  COMMAND render ${OUT}/nothing.bvh --out ${OUT}/video/never.mp4)
cli_test(view_missing_file 1 "nothing.bvh: no such file or folder" REQUIRES cli_clean
  COMMAND view ${OUT}/nothing.bvh)
cli_test(view_bad_port 1 "port 70000 out of range" REQUIRES cli_input
  COMMAND view ${OUT}/jog.bvh --port 70000)
# Clips of two skeletons of one run in one phase space (the two-skeleton run
# of multi_skeleton.cmake: a biped jog and the Truebones chicken's walk).
cli_test(plot_shared_manifold 0 "shared_manifold_pca.png \\(2 clips in one PCA"
  SETUP cli_viz_shared REQUIRES "cli_multi;cli_input"
  COMMAND plot-manifold ${OUT}/multi ${OUT}/jog.bvh ${FUNPHASE_SHARED_DATA}/truebones_chicken/Chicken_Walk.bvh
          --out ${OUT}/plots_shared --size 1200x700)
viz_check(plot_shared_manifold_png cli_viz_shared ${OUT}/plots_shared/shared_manifold_pca.png png 1200 700)
