# tools/slurm on a throwaway one-node Slurm cluster that the test starts and stops itself
# (Debian's slurm-wlm and munge, run as root): a 4-task array sweep plus its merge, and a task
# requeued at its time limit, both merged tables compared with a single run's. Skipped (exit 77,
# reason on stderr) where Slurm cannot start. It keeps both CPUs of its node busy: PROCESSORS 2.
add_test(NAME slurm/array-sweep
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_array_sweep.sh $<TARGET_FILE:tbe_sim>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm/array-sweep PROPERTIES LABELS slow TIMEOUT 420 SKIP_RETURN_CODE 77
                                                  PROCESSORS 2)
