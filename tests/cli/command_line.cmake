# A bad command line is an error like any other: exit code 1, one line.
cli_test(unknown_option 1 "--frobnicate" COMMAND info synthetic --frobnicate)
cli_test(bad_option_value 1 "--model: vae not in" COMMAND train --model vae --data synthetic --out ${OUT}/never)
cli_test(help_is_success 0 "Usage:" COMMAND train --help)
