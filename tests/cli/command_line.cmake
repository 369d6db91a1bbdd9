# A bad command line is an error like any other: exit code 1, one line.
cli_test(unknown_option 1 "--frobnicate" COMMAND info synthetic --frobnicate)
cli_test(bad_option_value 1 "--model: vae not in" COMMAND train --model vae --data synthetic --out ${OUT}/never)
cli_test(help_is_success 0 "Usage:" COMMAND train --help)
# One torch thread unless told (the fastest for the small presets, docs/training.md).
cli_test(threads_default_one 0 "--threads INT:INT in \\[0 - 4096\\]=1[^0-9]" COMMAND --help)
cli_test(threads_negative 1 "--threads: Value -2 not in range 0 to 4096" COMMAND --threads -2 info synthetic)
