# One model on several skeletons (docs/multi-skeleton.md): two --data sources
# at one rate, their names, the errors, evaluation on one of them, and a
# fine-tune (--init) on a skeleton.
set(CHICKEN ${FUNPHASE_SHARED_DATA}/truebones_chicken)
cli_test(train_two_sources 0 "4 clips from .*truebones_chicken.* as 'truebones_chicken'"
  SETUP cli_multi REQUIRES cli_clean
  COMMAND train --config tiny --joint-code heat --data synthetic --data ${CHICKEN} --out ${OUT}/multi --fps 30 --window 30 --stride 10
          --steps 10 --batch-size 8 --val-every 0 --checkpoint-every 10)
cli_test(train_sources_at_two_rates 1 "different frame rates .*pass --fps"
  COMMAND train --config tiny --data ${CHICKEN} --data ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh
          --out ${OUT}/never --steps 1)
cli_test(train_two_graphs_laplacian 1 "Laplacian joint code cannot be shared .*--joint-code heat"
  COMMAND train --config tiny --data synthetic --data ${CHICKEN} --out ${OUT}/never --fps 30 --window 30 --steps 1)
cli_test(train_sources_one_name 1 "are both named 'synthetic'"
  COMMAND train --config tiny --data synthetic --data synthetic --out ${OUT}/never --steps 1)
cli_test(eval_one_of_two_sources 0 "\\| FunPhase-8C \\|" REQUIRES cli_multi
  COMMAND eval --data ${CHICKEN} --runs ${OUT}/multi --split all --no-inbetween --no-superres --no-pca
          --out ${OUT}/multi_eval)
cli_test(reconstruct_zero_shot 0 "not one .* was trained on; it is read zero-shot" REQUIRES cli_multi
  COMMAND reconstruct ${OUT}/multi ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh --out ${OUT}/dog_zero_shot.bvh)
cli_test(train_init 0 "trained 5 steps .*validation: none \\(no validation windows\\)" REQUIRES cli_multi
  COMMAND train --init ${OUT}/multi --data ${CHICKEN} --out ${OUT}/finetuned --fps 30 --window 30 --stride 10
          --steps 5 --batch-size 8 --val-every 0)
cli_test(train_init_with_config 1 "--init takes the model of"
  COMMAND train --init ${OUT}/multi --config small --data ${CHICKEN} --out ${OUT}/never --steps 1)
# The same latent motion on another body: a biped jog encoded by the
# two-skeleton run, decoded on its chicken.
cli_test(encode_on_two_sources 0 "per-frame manifold" SETUP cli_multi_phases REQUIRES "cli_multi;cli_input"
  COMMAND encode ${OUT}/multi ${OUT}/jog.bvh --out ${OUT}/jog_multi.json)
cli_test(decode_on_named_skeleton 0 "wrote .*jog_as_chicken.bvh" SETUP cli_multi_decoded REQUIRES cli_multi_phases
  COMMAND decode ${OUT}/multi ${OUT}/jog_multi.json --skeleton truebones_chicken --out ${OUT}/jog_as_chicken.bvh)
cli_test(decoded_on_named_skeleton_has_its_joints 0 "skeleton: 40 joints, root Bip01_Pelvis" REQUIRES cli_multi_decoded
  COMMAND info ${OUT}/jog_as_chicken.bvh)
cli_test(decode_unknown_skeleton 1 "has no skeleton named 'horse'; its skeletons are 'synthetic', 'truebones_chicken'"
  REQUIRES cli_multi_phases
  COMMAND decode ${OUT}/multi ${OUT}/jog_multi.json --skeleton horse --out ${OUT}/never.bvh)
# Table 3's path: diffusion conditioned on the skeleton (the paper's species),
# generation on a named body, and AnyTop's metrics against that body's clips.
cli_test(train_diffusion_on_skeletons 0 "4 clips from .*truebones_chicken.* as 'truebones_chicken'.* 2 classes, from scratch"
  SETUP cli_multi_diff REQUIRES cli_multi
  COMMAND train-diffusion --ae ${OUT}/multi --condition skeleton --out ${OUT}/multi_diff --config tiny --steps 6
          --batch-size 8 --checkpoint-every 6)
cli_test(generate_on_named_skeleton 0 "wrote [^\n]*truebones_chicken_1\\.bvh \\(30 frames at 30 fps\\) on skeleton truebones_chicken, 40 joints"
  SETUP cli_multi_generated REQUIRES cli_multi_diff
  COMMAND generate ${OUT}/multi_diff --skeleton truebones_chicken --count 2 --steps 4 --out ${OUT}/gen_chicken)
cli_test(generated_on_named_skeleton_has_its_joints 0 "skeleton: 40 joints, root Bip01_Pelvis"
  REQUIRES cli_multi_generated
  COMMAND info ${OUT}/gen_chicken/truebones_chicken_0.bvh)
cli_test(generate_skeleton_and_other_class 1 "conditioned on the skeleton: --style 'synthetic' and --skeleton 'truebones_chicken'"
  REQUIRES cli_multi_diff
  COMMAND generate ${OUT}/multi_diff --style synthetic --skeleton truebones_chicken --out ${OUT}/never_gen)
cli_test(eval_zoo 0 "\\| truebones_chicken \\| 2 \\(32\\) \\| 4 \\([0-9]+\\) \\| [0-9.]+ \\| [0-9.]+ \\|" REQUIRES cli_multi_generated
  COMMAND eval-zoo --generated ${OUT}/gen_chicken --real ${CHICKEN} --label FunPhase --out ${OUT}/zoo_eval)
cli_test(eval_zoo_wrong_body 1 "is not the one of .*mann_dog.*" REQUIRES cli_multi_generated
  COMMAND eval-zoo --generated ${OUT}/gen_chicken --real ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh)
cli_test(eval_zoo_unpaired 1 "give one --real folder for each --generated folder"
  COMMAND eval-zoo --generated a --generated b --real c)
