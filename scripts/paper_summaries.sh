#!/usr/bin/env bash
# The summaries of the paper-regime campaign (docs/results/paper_subset/README.md), by one command:
#
#   scripts/paper_summaries.sh CAMPAIGN_DIR OUT_DIR [--figures DIR] [--tremor BIN] [--python BIN]
#                              [--split1 P,...] [--split2 P,...] [--exclude P,...] [--keep-view DIR]
#
# CAMPAIGN_DIR is a `tremor sweep` directory (index.csv and the point directories); it is only
# read: `tremor collapse` and `tremor validate-model --plot` write into the directory they
# analyse, so they analyse a view of it (a copy of index.csv and a symbolic link to each point
# directory) in a temporary directory, named `view` so that the files name it the same way on
# every machine. Into OUT_DIR go every collapse_*.json, closure_*.toml and validation_*.json of
# the README's table, and steady_window.json; into the figures directory (default docs/figures
# of this source tree) paper_fig1b.png .. paper_fig5.png (scripts/paper_figures.py) and
# paper_validation.png (the calibrated alternative on the first split's held-out points).
#
#   --split1, --split2  the held-out points (index.csv numbers) of the two calibrations with
#                       points held out (defaults below)
#   --exclude           points kept out of every calibration and checked apart: the runs at
#                       another p~ or e_n, which the closure's constants do not depend on
#   --keep-view DIR     build the view in DIR (which must not exist) and keep it
#   --tremor, --python  the binaries (default: build/openmp/tremor of this tree, else tremor on
#                       PATH; /usr/bin/python3)
#
# Exit status: 0 when every file was written; 1 when a step failed (each is named on stderr;
# the others still run); 2 for a bad command line or an unreadable campaign.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
tree=$(cd "$here/.." && pwd)

# The held-out points: each split spreads over Gamma (0.5 .. 100), A~ (0.001 .. 0.1) and
# I_wall (1e-2, 1e-3), and leaves at least one calibration run at every Gamma and I_wall.
#   split 1: p0002 (Gamma 10, A~ 0.03), p0005 (30, 0.01), p0009 (100, 0.005), p0019 (3, 0.01),
#            p0023 (0.5, 0.01), p0028 (10, 0.01, I_wall 1e-3)
#   split 2: p0004 (10, 0.003), p0006 (30, 0.03), p0008 (100, 0.01), p0021 (3, 0.1),
#            p0022 (0.5, 0.001), p0030 (30, 0.03, I_wall 1e-3)
# Kept out of every calibration: p0024, p0025 (p~ = 1e-5), p0026, p0027 (e_n = 0.2).
split1=2,5,9,19,23,28
split2=4,6,8,21,22,30
exclude=24,25,26,27
figures=$tree/docs/figures
tremor=
python=/usr/bin/python3
keep_view=

usage() { sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
[ $# -ge 2 ] || usage
campaign=$1 out=$2
shift 2
while [ $# -gt 0 ]; do
  case $1 in
    --figures) figures=${2:?--figures needs a directory}; shift 2 ;;
    --tremor) tremor=${2:?--tremor needs a binary}; shift 2 ;;
    --python) python=${2:?--python needs a binary}; shift 2 ;;
    --split1) split1=${2:?--split1 needs points}; shift 2 ;;
    --split2) split2=${2:?--split2 needs points}; shift 2 ;;
    --exclude) exclude=${2:?--exclude needs points}; shift 2 ;;
    --keep-view) keep_view=${2:?--keep-view needs a directory}; shift 2 ;;
    *) echo "paper_summaries.sh: unknown option $1" >&2; usage ;;
  esac
done
if [ -z "$tremor" ]; then
  if [ -x "$tree/build/openmp/tremor" ]; then tremor=$tree/build/openmp/tremor; else tremor=$(command -v tremor || true); fi
fi
[ -n "$tremor" ] && [ -x "$tremor" ] || { echo "paper_summaries.sh: no tremor binary (give --tremor)" >&2; exit 2; }
[ -f "$campaign/index.csv" ] || { echo "paper_summaries.sh: $campaign/index.csv: no such file" >&2; exit 2; }
for list in "$split1" "$split2" "$exclude"; do
  [[ $list =~ ^[0-9]+(,[0-9]+)*$ ]] || { echo "paper_summaries.sh: '$list' is not a list of point numbers" >&2; exit 2; }
done
campaign=$(cd "$campaign" && pwd)
mkdir -p "$out" "$figures" || exit 2
out=$(cd "$out" && pwd)
figures=$(cd "$figures" && pwd)
tremor=$(cd "$(dirname "$tremor")" && pwd)/$(basename "$tremor")

# The view.
if [ -n "$keep_view" ]; then
  [ ! -e "$keep_view" ] || { echo "paper_summaries.sh: $keep_view exists" >&2; exit 2; }
  mkdir -p "$keep_view" || exit 2
  work=$(cd "$keep_view" && pwd)
else
  work=$(mktemp -d) || exit 2
  trap 'rm -rf "$work"' EXIT
fi
view=$work/view
mkdir "$view" || exit 2
cp "$campaign/index.csv" "$view/index.csv" || exit 2
[ ! -f "$campaign/campaign.toml" ] || cp "$campaign/campaign.toml" "$view/" || exit 2
tail -n +2 "$view/index.csv" | cut -d, -f2 | while read -r dir; do
  [ -z "$dir" ] || [ ! -d "$campaign/$dir" ] || ln -s "$campaign/$dir" "$view/$dir"
done
cd "$work" || exit 2

failed=()
step() { echo "+ $*" >&2; }
fail() { echo "paper_summaries.sh: FAILED: $*" >&2; failed+=("$*"); }

# collapse NAME OPTIONS...: collapse_NAME.json and closure_NAME.toml (the campaign line of its
# provenance names the campaign, not the view).
collapse() {
  local name=$1; shift
  rm -f view/closure.toml
  step tremor collapse view --bootstrap 200 --json "$@"
  if ! "$tremor" collapse view --bootstrap 200 --json "$@" > "$out/collapse_$name.json" 2> view/collapse.err; then
    cat view/collapse.err >&2; fail "collapse $name"; return 1
  fi
  if [ ! -f view/closure.toml ]; then fail "collapse $name: no closure.toml (a fit failed; collapse_$name.json says which)"; return 1; fi
  sed "s|^campaign = \"view\"\$|campaign = \"$(basename "$campaign") (scripts/paper_summaries.sh)\"|" view/closure.toml \
    > "$out/closure_$name.toml"
}

# validate FILE OPTIONS...: validation_FILE.json from view/closure.toml. Exit status 1 means no
# point could be solved; the JSON still says why at each.
validate() {
  local name=$1; shift
  step tremor validate-model view --calibration view/closure.toml --json "$@"
  "$tremor" validate-model view --calibration view/closure.toml --json "$@" > "$out/validation_$name.json" 2> view/validate.err
  case $? in
    0) ;;
    1) echo "paper_summaries.sh: validation_$name: no point solved (see the file)" >&2 ;;
    *) cat view/validate.err >&2; fail "validate-model $name" ;;
  esac
}

# Points not finished yet are dropped from the lists (tremor collapse --hold-out refuses them).
finished() {
  local kept
  kept=$(awk -F, -v list="$1" 'BEGIN { n = split(list, p, ","); for (i = 1; i <= n; i++) want[p[i]] = 1 }
                                 NR > 1 && ($1 in want) && $3 == "done" { printf "%s%s", sep, $1; sep = "," }' view/index.csv)
  [ "$kept" = "$1" ] || echo "paper_summaries.sh: of points $1 only '$kept' are finished" >&2
  echo "$kept"
}
split1=$(finished "$split1") split2=$(finished "$split2") exclude=$(finished "$exclude")
[ -n "$split1" ] && [ -n "$split2" ] || { echo "paper_summaries.sh: no finished held-out point" >&2; exit 2; }
holdout1=$split1${exclude:+,$exclude}
holdout2=$split2${exclude:+,$exclude}
# The calibrated alternative (docs/validation.md, "The calibrated alternative") and two of its parts.
common=(--slip --F-form power_crossover --F-small-exponent 0.25 --wall-form drive_power --wall-values layer
        --fit-temperature)
alternative=("${common[@]}" --slip-vibrated --z0-form drive_power)

# The claims (every finished point; the fabric at the paper's I = 1e-4 and at 2e-3, where the
# quick campaign's numbers are).
collapse all --fabric-I 1e-4 && validate all_in_sample --extrapolate 2
"$tremor" collapse view --bootstrap 0 --fabric-I 2e-3 --json > "$out/collapse_all_fabric_I2e-3.json" 2> /dev/null ||
  fail "collapse all_fabric_I2e-3"

# The candidates, on the first split's held-out points (and the points of another p~ or e_n,
# checked apart: validation_*_transfer).
collapse paper --hold-out "$holdout1" && validate paper --extrapolate 3 --points "$split1"
collapse paper_T0_s1 --hold-out "$holdout1" --T0-exponent 1 &&
  validate paper_T0_s1 --extrapolate 3 --points "$split1" &&
  validate paper_T0_s1_equilibrium --extrapolate 3 --points "$split1" --top-bc equilibrium
collapse kim_kamrin_F --hold-out "$holdout1" --F-form power_crossover --F-small-exponent 0.25 &&
  validate kim_kamrin_F --extrapolate 3 --points "$split1"
collapse slip --hold-out "$holdout1" --slip && validate slip --extrapolate 3 --points "$split1"
collapse fit_z0_c --hold-out "$holdout1" --fit-temperature && validate fit_z0_c --extrapolate 3 --points "$split1"
collapse alternative_without_vibrated_slip --hold-out "$holdout1" "${common[@]}" --z0-form drive_power &&
  validate alternative_without_vibrated_slip --extrapolate 3 --points "$split1"
collapse alternative_with_constant_z0 --hold-out "$holdout1" "${common[@]}" --slip-vibrated &&
  validate alternative_with_constant_z0 --extrapolate 3 --points "$split1"
collapse alternative --hold-out "$holdout1" "${alternative[@]}" &&
  validate alternative --extrapolate 3 --points "$split1" &&
  validate alternative_equilibrium --extrapolate 3 --points "$split1" --top-bc equilibrium &&
  { [ -z "$exclude" ] || validate alternative_transfer --extrapolate 3 --points "$exclude"; } &&
  { step tremor validate-model view --calibration view/closure.toml --extrapolate 3 --points "$split1" --plot
    "$tremor" validate-model view --calibration view/closure.toml --extrapolate 3 --points "$split1" --plot \
      > /dev/null 2> view/validate.err && cp view/validation.png "$figures/paper_validation.png" ||
      { cat view/validate.err >&2; fail "validate-model --plot (paper_validation.png)"; }; }

# The second split, and the alternative calibrated on every point of p~ = 1e-4, e_n = 0.5: the
# calibration to use.
collapse alternative_split2 --hold-out "$holdout2" "${alternative[@]}" &&
  validate alternative_split2 --extrapolate 3 --points "$split2" &&
  validate alternative_equilibrium_split2 --extrapolate 3 --points "$split2" --top-bc equilibrium
collapse paper_split2 --hold-out "$holdout2" && validate paper_split2 --extrapolate 3 --points "$split2"
if [ -n "$exclude" ]; then
  collapse alternative_all --hold-out "$exclude" "${alternative[@]}" &&
    validate alternative_all_transfer --extrapolate 3 --points "$exclude"
else
  collapse alternative_all "${alternative[@]}"
fi

# The steady window: mu_wall = -<F_x>/<F_z> of the top wall's force and T_yy/p of the layer
# nearest z = 6 d in the first and the second half of each run's window, each from 5 block means.
step steady_window.json
PYTHONPATH=$tree/python "$python" - view > "$out/steady_window.json" <<'EOF' || fail "steady_window.json"
import json, sys
import numpy as np
import tremor_io
out = {}
for p in tremor_io.load_campaign(sys.argv[1]).done:
    run, a = p.run(), p.analysis()
    obs = run.samples
    s, f = np.asarray(obs["strain"]), np.asarray(obs["walls/force_top"])
    T, z = np.asarray(obs["layers/temperature"]), np.asarray(obs["layers/z"])
    k, pressure = int(np.argmin(abs(z - 6))), run.parameters["drive"]["pressure"]
    s0 = a.window["from_strain"]
    mid = 0.5 * (s0 + s.max())
    halves = []
    for m in ((s >= s0) & (s < mid), s >= mid):
        blocks = np.array_split(np.where(m)[0], 5)
        mu = np.array([-f[b, 0].mean() / f[b, 2].mean() for b in blocks])
        th = np.array([T[b, k, 1].mean() / pressure for b in blocks])  # T_yy / p at z = 6 d
        zt = np.asarray(obs["walls/z_top"])[m].mean()
        halves.append(dict(mu_wall=mu.mean(), mu_wall_error=mu.std(ddof=1) / 2, theta_z6=th.mean(),
                           theta_z6_error=th.std(ddof=1) / 2, z_top=zt))
    out[p.name] = dict(strain=[s0, mid, float(s.max())], halves=halves)
json.dump(out, sys.stdout, indent=1)
EOF

# The figures (their collapse: every finished point, the fabric at I = 1e-4).
step paper_figures.py view --out "$figures" --tremor "$tremor" --bootstrap 200 --fabric-I 1e-4
"$python" "$here/paper_figures.py" view --out "$figures" --tremor "$tremor" --bootstrap 200 --fabric-I 1e-4 >&2 ||
  fail "paper_figures.py"

if [ ${#failed[@]} -gt 0 ]; then
  echo "paper_summaries.sh: ${#failed[@]} step(s) failed:" >&2
  printf '  %s\n' "${failed[@]}" >&2
  exit 1
fi
echo "paper_summaries.sh: summaries in $out, figures in $figures" >&2
