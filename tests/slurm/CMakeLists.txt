# tools/slurm on a throwaway one-node Slurm cluster that the test starts and stops itself
# (Debian's slurm-wlm and munge, run as root): a 4-task array sweep plus its merge, and a task
# requeued at its time limit, both merged tables compared with a single run's. Skipped (exit 77,
# reason on stderr) where Slurm cannot start. It keeps both CPUs of its node busy: PROCESSORS 2.
add_test(NAME slurm/array-sweep
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_array_sweep.sh $<TARGET_FILE:tbe_sim>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm/array-sweep PROPERTIES LABELS slow TIMEOUT 420 SKIP_RETURN_CODE 77
                                                  PROCESSORS 2)

# tools/slurm without Slurm: parallel.sh (GNU parallel) and the sbatch scripts it runs: a shard
# of errored episodes (exit 4) is finished, OUT is never read by parallel, flags with spaces pass
# in SWEEP_FLAGS_FILE, merges take turns under $OUT/.merge.lock, and USR1 or TERM to a task stops
# tbe_sim within seconds mid-episode. Skipped (77) without GNU parallel or flock.
foreach(case exit4 names flags-file merge-lock stop)
  add_test(NAME slurm/parallel-${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_parallel.sh $<TARGET_FILE:tbe_sim>
                   ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(slurm/parallel-${case} PROPERTIES LABELS quick TIMEOUT 120
                                                         SKIP_RETURN_CODE 77 PROCESSORS 2)
endforeach()
set_tests_properties(slurm/parallel-stop PROPERTIES LABELS slow)
