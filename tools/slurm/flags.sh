# shellcheck shell=bash
# The flags of `experiment grasp` that submit.sh and parallel.sh give every shard, from
#   SWEEP_FLAGS       words split at white space, no quoting (flags and values without spaces)
#   SWEEP_FLAGS_FILE  a file of more flags, one argument a line, taken as is (spaces, quotes and
#                     '*' stay), e.g. the two lines `--config` and `/data/my configs/c.yaml`
# Source it, then `sweep_argv || exit 2`: sets SWEEP_ARGV, every argument followed by the ASCII
# unit separator (0x1f, which no argument may hold), the one variable that carries them through
# the environment to sweep.sbatch (Slurm's --export, GNU parallel), which splits it back.
sweep_argv() {
  local -a flags=() more=()
  local f
  read -ra flags <<<"${SWEEP_FLAGS-}"
  if [ -n "${SWEEP_FLAGS_FILE-}" ]; then
    # -f: a regular file (or a link to one); a FIFO would block the read.
    if [ ! -f "$SWEEP_FLAGS_FILE" ]; then
      echo "$(basename "$0"): SWEEP_FLAGS_FILE=$SWEEP_FLAGS_FILE: no such regular file" >&2
      return 2
    fi
    mapfile -t more <"$SWEEP_FLAGS_FILE"
    flags+=("${more[@]}")
  fi
  SWEEP_ARGV=
  for f in "${flags[@]}"; do
    if [[ "$f" == *$'\x1f'* ]]; then
      echo "$(basename "$0"): a flag holds the byte 0x1f, which separates them: $f" >&2
      return 2
    fi
    SWEEP_ARGV+="$f"$'\x1f'
  done
}
