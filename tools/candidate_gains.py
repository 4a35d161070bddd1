#!/usr/bin/env python3
"""How much the information gain has to choose from: the spread of the candidates' expected gains
in `tbe_sim --log` files.

    python3 tools/candidate_gains.py LOG.jsonl [LOG.jsonl ...]

For every planning iteration of every log (the lines with an "iteration"), the expected gains
of its candidates give: the best, the mean (what a uniformly drawn candidate, the uninformed
baseline, gets on average), and the share of candidates with no expected gain. Prints the
number of iterations, how many measured a contact, and the mean and median over iterations of
mean / best and of the zero-gain share. A mean / best near 1 says that the candidates are
about equally informative, so choosing by information gain can gain little over a uniform
choice. Exit 2 for an unreadable or malformed log. Standard library only.
"""

import json
import statistics
import sys


def fail(message):
    print("candidate_gains: " + message, file=sys.stderr)
    sys.exit(2)


def iterations(path):
    """The (gains, contact) pairs of the planning iterations of one log."""
    out = []
    n = 0
    try:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                rec = json.loads(line)
                if "iteration" not in rec:
                    continue  # the grasp's line
                # A candidate the planner's screen dropped carries the screen's gain, over
                # fewer particles: not comparable, so left out.
                gains = [float(c["expected_gain"]) for c in rec["candidates"]
                         if not c.get("screened_out", False)]
                out.append((gains, bool(rec["contact"])))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except (ValueError, KeyError, TypeError) as e:
        fail(f"{path}: line {n}: not a tbe_sim --log line (no {e})")
    return out


def main(paths):
    if not paths:
        print(__doc__.strip().split("\n\n")[1].strip(), file=sys.stderr)
        return 2
    share, zero, contacts = [], [], 0
    for path in paths:
        for gains, contact in iterations(path):
            contacts += contact
            if not gains:
                continue
            best = max(gains)
            if best > 0:
                share.append(statistics.fmean(gains) / best)
            zero.append(sum(g <= 0 for g in gains) / len(gains))
    if not share:
        print("candidate_gains: no iteration with a positive expected gain", file=sys.stderr)
        return 2
    print(f"iterations {len(zero)} ({contacts} measured a contact)")
    print(f"mean / best expected gain: mean {statistics.fmean(share):.3f}, "
          f"median {statistics.median(share):.3f}")
    print(f"share of candidates with no expected gain: mean {statistics.fmean(zero):.3f}, "
          f"median {statistics.median(zero):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
