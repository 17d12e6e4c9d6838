#!/usr/bin/env bash
# Mutation testing of the physics cores with mutmut 2 (not part of CI; docs/testing.md has the
# scores). Usage, from anywhere:
#
#   bash tools/mutation.sh [MODULE ...]      # MODULE: eos kernel convergence limit analytical
#
# mutmut lives in a throwaway venv ($MUTVENV, default /tmp/mutvenv, made with
# --system-site-packages so that dolfinx, numba, scipy and pytest come from Debian); it is not
# part of the project's install. Each module is mutated in its own copy of the repository
# ($MUTWORK/MODULE, default /tmp/mutwork), never in the work tree, under nice -n 15 with one
# numba thread. MUTREV=<commit> mutates and tests that commit's files. MUTSURVIVORS=1 keeps an
# earlier run's copy and results, brings the work tree's tests/ into it and runs again only the
# mutants that survived (tests are only added, so a killed mutant stays killed). Per module it writes MODULE.results (mutmut's summary) and MODULE.survivors
# (the diff of every surviving mutant) to $MUTWORK.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
VENV=${MUTVENV:-/tmp/mutvenv}
WORK=${MUTWORK:-/tmp/mutwork}
if [ ! -x "$VENV/bin/mutmut" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
  "$VENV/bin/pip" install -q "mutmut<3"
fi
declare -A SOURCE=(
  [eos]=sph/eos.py
  [kernel]=sph/kernel.py
  [convergence]=ancm_fenicsx/study/convergence.py
  [limit]=ancm_fenicsx/study/limit.py
  [analytical]=ancm_fenicsx/loads/analytical.py
)
# the fast test subset that exercises each module (a few seconds a run): files, then -k
declare -A TESTS=(
  [eos]="tests/sph/test_eos.py tests/sph/test_references.py"
  [kernel]="tests/sph/test_kernel.py tests/sph/test_references.py"
  [convergence]="tests/study/test_convergence.py"
  [limit]="tests/study/test_sweep.py"
  [analytical]="tests/loads/test_analytical.py"
)
declare -A KEYWORDS=(
  [eos]="tait"
  [kernel]="kernel or wendland or gradient"
  [limit]="critical_modulus or error or elastic or transfer or refinement or probe or elevation or crossing"
)
modules=("$@")
[ ${#modules[@]} -gt 0 ] || modules=(eos kernel convergence limit analytical)
mkdir -p "$WORK"
export NUMBA_NUM_THREADS=1 PYTHONDONTWRITEBYTECODE=1
for m in "${modules[@]}"; do
  src=${SOURCE[$m]:?unknown module $m}
  copy="$WORK/$m"
  if [ "${MUTSURVIVORS:-0}" = 1 ]; then
    [ -f "$copy/.mutmut-cache" ] || { echo "no earlier run in $copy"; exit 1; }
    rm -rf "$copy/tests" && cp -r "$REPO/tests" "$copy/tests" && cp "$REPO/pyproject.toml" "$copy/"
    ids=$(cd "$copy" && "$VENV/bin/mutmut" result-ids survived 2>/dev/null)
  else
    rm -rf "$copy"
    mkdir -p "$copy"
    # the committed files of $MUTREV (default HEAD): MUTREV=<commit> scores an older suite
    git -C "$REPO" archive "${MUTREV:-HEAD}" | tar -x -C "$copy"
    ids=""
  fi
  tests=""
  for t in ${TESTS[$m]}; do  # test files the revision does not have are left out
    case $t in tests/*.py) [ -f "$copy/$t" ] || continue ;; esac
    tests="$tests $t"
  done
  runner="$VENV/bin/python -m pytest -x -q -p no:cacheprovider$tests"
  [ -z "${KEYWORDS[$m]:-}" ] || runner="$runner -k '${KEYWORDS[$m]}'"
  echo "== $m: $src ($runner)"
  start=$(date +%s)
  for id in ${ids:-all}; do
    [ "$id" = all ] && id=""
    (cd "$copy" && PYTHONPATH="$copy" nice -n 15 "$VENV/bin/mutmut" run $id \
       --paths-to-mutate "$src" --tests-dir tests --runner "$runner" --no-progress \
       >/dev/null 2>&1 || true)
  done
  (cd "$copy" && "$VENV/bin/mutmut" results > "$WORK/$m.results" 2>&1 || true)
  : > "$WORK/$m.survivors"
  for id in $(cd "$copy" && "$VENV/bin/mutmut" result-ids survived 2>/dev/null); do
    (cd "$copy" && "$VENV/bin/mutmut" show "$id" >> "$WORK/$m.survivors" 2>&1)
  done
  killed=$(cd "$copy" && "$VENV/bin/mutmut" result-ids killed 2>/dev/null | wc -w)
  survived=$(cd "$copy" && "$VENV/bin/mutmut" result-ids survived 2>/dev/null | wc -w)
  timeout=$(cd "$copy" && "$VENV/bin/mutmut" result-ids timeout 2>/dev/null | wc -w)
  suspicious=$(cd "$copy" && "$VENV/bin/mutmut" result-ids suspicious 2>/dev/null | wc -w)
  total=$((killed + survived + timeout + suspicious))
  echo "$m: killed $killed, timeout $timeout, suspicious $suspicious, survived $survived" \
       "of $total; score $(( total ? 100 * (total - survived) / total : 0 )) %" \
       "($(( $(date +%s) - start )) s)"
done
