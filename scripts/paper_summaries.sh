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
# every machine. Into OUT_DIR go the copy of index.csv, every collapse_*.json, closure_*.toml
# and validation_*.json of the README's table, steady_window.json and claims.json; into the
# figures directory (default docs/figures of this source tree) paper_fig1b.png .. paper_fig5.png
# (scripts/paper_figures.py) and paper_validation.png (the calibrated alternative on the first
# split's held-out points).
#
#   --split1, --split2  the held-out points (index.csv numbers) of the two calibrations with
#                       points held out (defaults below)
#   --exclude           points kept out of every calibration and checked apart: the runs at
#                       another p~ or e_n, for which the closure has no term
#   --keep-view DIR     build the view in DIR (which must not exist) and keep it
#   --tremor, --python  the binaries (default: build/openmp/tremor of this tree, else tremor on
#                       PATH; /usr/bin/python3)
#   --analyze-with BIN  the tremor that re-analyses a point whose analysis.h5 has another window
#                       than the campaign's [analysis] from_strain (default: --tremor); the new
#                       analysis.h5 goes into the view, the point's own is left as it is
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
analyzer=

usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0" >&2; exit 2; }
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
    --analyze-with) analyzer=${2:?--analyze-with needs a binary}; shift 2 ;;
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
analyzer=${analyzer:-$tremor}
[ -x "$analyzer" ] || { echo "paper_summaries.sh: $analyzer: not an executable" >&2; exit 2; }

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
cp view/index.csv "$out/index.csv" || exit 2

failed=()
step() { echo "+ $*" >&2; }
fail() { echo "paper_summaries.sh: FAILED: $*" >&2; failed+=("$*"); }

# Every point analysed with the campaign's window: a point whose analysis.h5 starts elsewhere (it
# was analysed again by hand) becomes a directory of links to its files, analysed in the view.
PYTHONPATH=$tree/python "$python" - view > view/windows.txt <<'EOF' || { echo "paper_summaries.sh: cannot read the points' windows" >&2; exit 2; }
import os, sys, tomllib
import tremor_io
campaign = tremor_io.load_campaign(sys.argv[1])
if campaign.campaign_toml is not None:
    wanted = tomllib.loads(campaign.campaign_toml).get("analysis", {}).get("from_strain")
    for p in campaign.done:
        if wanted is not None and os.path.isfile(os.path.join(p.dir, "analysis.h5")):
            found = p.analysis().window["from_strain"]
            if abs(found - wanted) > 1e-12:
                print(os.path.basename(p.dir), wanted, found)
EOF
while read -r dir wanted found; do
  echo "paper_summaries.sh: $dir: analysis.h5 from strain $found, the campaign's window from $wanted: analysed again in the view" >&2
  rm "view/$dir" && mkdir "view/$dir" || exit 2
  for file in "$campaign/$dir"/*; do
    [ "$(basename "$file")" = analysis.h5 ] || ln -s "$file" "view/$dir/"
  done
  step tremor analyze "view/$dir" --from-strain "$wanted"
  "$analyzer" analyze "view/$dir" --from-strain "$wanted" > /dev/null 2> view/analyze.err ||
    { cat view/analyze.err >&2; fail "analyze $dir"; ln -s "$campaign/$dir/analysis.h5" "view/$dir/"; }
done < view/windows.txt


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
# The calibrated alternative (docs/validation.md, "The calibrated alternative") and three of its parts.
common=(--slip --F-form power_crossover --F-small-exponent 0.25 --wall-form drive_power --fit-temperature)
alternative=("${common[@]}" --wall-values exponential --slip-vibrated --z0-form drive_power)

# The claims (every finished point; the fabric at the paper's I = 1e-4, at 3e-4, the lowest bulk I
# of the vibrated runs, and at 2e-3, where the quick campaign's numbers are).
collapse all --fabric-I 1e-4 && validate all_in_sample --extrapolate 2
for fabric in "3e-4 0.3" "2e-3 0.2"; do
  set -- $fabric
  step tremor collapse view --bootstrap 0 --fabric-I "$1" --fabric-window "$2" --json
  "$tremor" collapse view --bootstrap 0 --fabric-I "$1" --fabric-window "$2" --json \
    > "$out/collapse_all_fabric_I$1.json" 2> /dev/null || fail "collapse all_fabric_I$1"
done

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
collapse alternative_without_vibrated_slip --hold-out "$holdout1" "${common[@]}" --wall-values exponential \
  --z0-form drive_power && validate alternative_without_vibrated_slip --extrapolate 3 --points "$split1"
collapse alternative_with_constant_z0 --hold-out "$holdout1" "${common[@]}" --wall-values exponential --slip-vibrated &&
  validate alternative_with_constant_z0 --extrapolate 3 --points "$split1"
collapse alternative_with_wall_layer --hold-out "$holdout1" "${common[@]}" --wall-values layer --slip-vibrated \
  --z0-form drive_power && validate alternative_with_wall_layer --extrapolate 3 --points "$split1"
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

# The numbers of docs/validation.md's claims that no tremor command gives: per run the wall
# slips, the homogeneity of the unvibrated runs, both exponential fits of analysis.h5 and the
# wall layer's Theta; the stress-fabric relation in the xz form; each vibrated run against the
# unvibrated one at the same I_wall; T0 against (A 2 pi f)^2 at fixed A~ and at fixed Gamma
# (unweighted least squares of ln T0 on ln x, the error from the residuals); z0 per Gamma and
# against A~; z0 against p~, e_n and I_wall at the same drive.
step claims.json
PYTHONPATH=$tree/python "$python" - view "$out/collapse_all.json" > "$out/claims.json" <<'EOF' || fail "claims.json"
import json, math, sys
import numpy as np
import tremor_io

view, collapse_json = sys.argv[1], sys.argv[2]
by_range = {r["dir"]: r["Theta0_by_range"] for r in json.load(open(collapse_json))["runs"]}


def line(x, y):
    """Unweighted least squares y = a + s x: s with its error from the residuals, rms."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    A = np.vstack([np.ones_like(x), x]).T
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = len(x) - 2
    cov = (res @ res) / dof * np.linalg.inv(A.T @ A) if dof > 0 else None
    return dict(slope=coef[1], slope_error=math.sqrt(cov[1, 1]) if dof > 0 else None, rms=float(np.sqrt(np.mean(res**2))))


runs = []
for p in tremor_io.load_campaign(view).done:
    a, scene = p.analysis(), p.run().parameters
    g, prof = a.global_, a.profiles
    z, count = np.asarray(prof["z"]), np.asarray(prof["count"])
    bulk = np.asarray(prof["bulk"]).astype(bool)
    inside = [k for k in range(len(z)) if count[k] > 0.5 and -0.01 <= z[k] <= g["gap"] + 0.01]
    first, last = inside[0], inside[-1]  # the layers next to the walls
    ux, theta, I = np.asarray(prof["u_x"]), np.asarray(prof["Theta"]), np.asarray(prof["I"])
    r = dict(name=p.name, gamma=g["vibration_gamma"], amplitude=g["amplitude"], pressure=g["pressure"],
             friction=scene["contact"]["friction"], restitution=scene["contact"]["restitution"],
             I_wall=scene["drive"]["inertial_number"], mu_wall=g["mu_wall"], mu_wall_error=g["mu_wall_error"],
             bottom_slip=ux[first] / g["wall_speed"], top_slip=1 - ux[last] / g["wall_speed"],
             theta_wall_layer=theta[first], T0_reference=a.T0_reference,
             bulk_theta_ratio=theta[bulk].max() / theta[bulk].min(), bulk_I_ratio=I[bulk].max() / I[bulk].min(),
             bulk_I_over_I_wall=float(np.exp(np.mean(np.log(I[bulk])))) / scene["drive"]["inertial_number"])
    for name, fit in a.fits.items():
        r[name] = {k: fit.get(k) for k in ("ok", "Theta0", "Theta0_error", "z0", "z0_error", "Theta_inf",
                                           "Theta_inf_error", "T0")}
        r[name]["chi2_dof"] = fit["chi2"] / fit["dof"] if fit["dof"] > 0 else None
    r["_theta"] = theta[bulk]
    r["_fabric"] = [(prof["mu"][k], prof["mu_fabric"][k], prof["mu_fabric_xz"][k], theta[k]) for k in np.flatnonzero(bulk)]
    runs.append(r)

base = [r for r in runs if r["pressure"] == 1e-4 and r["restitution"] == 0.5 and r["friction"] == 0.5]
still = {r["I_wall"]: r for r in base if r["gamma"] == 0}
out = dict(runs=[{k: v for k, v in r.items() if not k.startswith("_")} for r in runs])

# The stress-fabric relation mu = (2/5)(a_c + a_n + 3/2 a_t) over the bulk layers of mu_g = 0.5 with
# mu >= 0.1 and Theta < 0.1: with the anisotropies' magnitudes (as tremor collapse) and with their xz
# components (mu_fabric_xz of analysis.h5).
rows = np.array([f for r in runs if r["friction"] == 0.5 for f in r["_fabric"]], float)
rows = rows[(rows[:, 0] >= 0.1) & (rows[:, 3] < 0.1)]
out["stress_fabric"] = dict(records=len(rows), theta_max=rows[:, 3].max())
for name, column in (("magnitudes", 1), ("xz", 2)):
    dev = rows[:, column] / rows[:, 0] - 1
    out["stress_fabric"][name] = dict(mean=dev.mean(), error=dev.std(ddof=1) / math.sqrt(len(dev)), spread=dev.std(ddof=1))

# Vibrated against unvibrated at the same I_wall: friction and temperature.
out["against_no_vibration"] = []
for r in base:
    n = still.get(r["I_wall"])
    if r["gamma"] == 0 or n is None or len(n["_theta"]) != len(r["_theta"]):
        continue
    ratio = r["_theta"] / n["_theta"]
    out["against_no_vibration"].append(dict(
        name=r["name"], mu_ratio=r["mu_wall"] / n["mu_wall"],
        mu_sigmas=(r["mu_wall"] - n["mu_wall"]) / math.hypot(r["mu_wall_error"], n["mu_wall_error"]),
        theta_ratio_mean=float(np.exp(np.mean(np.log(ratio)))), theta_ratio_range=[ratio.min(), ratio.max()]))


# T0 = Theta0 p / rho against x = (A 2 pi f)^2 over subsets of one I_wall, p~ and e_n: at fixed A~ over
# Gamma, at fixed Gamma over A~. Theta0 of the bulk fit, of the layer next to the wall, and of the fit
# over each of the collapse's --theta0-ranges.
def slope(rs, theta0):
    return line([math.log(r["T0_reference"]) for r in rs], [math.log(theta0(r) * r["pressure"]) for r in rs])


subsets = {}
for label, pick in (("A~ = 0.01, Gamma = 0.5 .. 100", lambda r: r["amplitude"] == 0.01),
                    ("A~ = 0.01, Gamma = 3 .. 100", lambda r: r["amplitude"] == 0.01 and r["gamma"] > 2.9),
                    ("A~ = 0.01, Gamma = 10 .. 100", lambda r: r["amplitude"] == 0.01 and r["gamma"] > 9.9),
                    ("Gamma = 10, A~ = 0.001 .. 0.1", lambda r: abs(r["gamma"] - 10) < 0.1),
                    ("Gamma = 30, A~ = 0.003 .. 0.03", lambda r: abs(r["gamma"] - 30) < 0.1),
                    ("Gamma >= 10", lambda r: r["gamma"] > 9.9),
                    ("every vibrated run", lambda r: r["gamma"] > 0)):
    for I_wall in (1e-2, 1e-3):
        rs = [r for r in base if r["gamma"] > 0 and r["I_wall"] == I_wall and r["exponential"]["ok"] and pick(r)]
        if len(rs) < 3:
            continue
        x = [r["T0_reference"] for r in rs]
        subsets[f"{label}, I_wall = {I_wall:g}"] = dict(
            points=[r["name"][:5] for r in rs], decades=math.log10(max(x) / min(x)),
            bulk_fit=slope(rs, lambda r: r["exponential"]["Theta0"]), wall_layer=slope(rs, lambda r: r["theta_wall_layer"]),
            by_range=[slope(rs, lambda r: by_range[r["name"]][k])["slope"] for k in range(len(by_range[rs[0]["name"]]))])
out["T0_subsets"] = subsets


# z0 over Gamma and A~ at p~ = 1e-4, e_n = 0.5, per I_wall: the mean per Gamma (error std / sqrt(n)),
# and the slope of ln z0 on ln A~ at each Gamma with 3 runs or more; for both exponential fits.
out["z0_by_gamma"] = []
for I_wall in (1e-2, 1e-3):
    for gamma in sorted({round(r["gamma"], 6) for r in base if r["gamma"] > 0 and r["I_wall"] == I_wall}):
        rs = [r for r in base if abs(r["gamma"] - gamma) < 1e-6 * gamma and r["I_wall"] == I_wall]
        group = dict(I_wall=I_wall, gamma=gamma, points=[r["name"][:5] for r in rs], amplitude=[r["amplitude"] for r in rs])
        for fit in ("exponential", "exponential_plateau"):
            z0 = np.array([r[fit]["z0"] for r in rs if r[fit]["ok"]])
            group[fit] = dict(z0=z0.tolist(), mean=z0.mean(), error=z0.std(ddof=1) / math.sqrt(len(z0)) if len(z0) > 1 else None,
                              spread=z0.std(ddof=1) if len(z0) > 1 else None)
            if len(z0) >= 3:
                group[fit]["amplitude_slope"] = line([math.log(r["amplitude"]) for r in rs if r[fit]["ok"]], np.log(z0))
        out["z0_by_gamma"].append(group)


# z0 against p~, e_n and I_wall: the same drive, one parameter changed.
def find(gamma, amplitude, I_wall=1e-2, pressure=1e-4, restitution=0.5):
    for r in runs:
        if (abs(r["gamma"] / gamma - 1) < 1e-6 and abs(r["amplitude"] / amplitude - 1) < 1e-6 and r["I_wall"] == I_wall
                and r["pressure"] == pressure and r["restitution"] == restitution and r["friction"] == 0.5):
            return r


out["z0_pairs"] = []
for label, changed, reference in (
        ("p~ = 1e-5 / 1e-4, Gamma = 10, A~ = 0.03", find(10, 0.03, pressure=1e-5), find(10, 0.03)),
        ("p~ = 1e-5 / 1e-4, Gamma = 30, A~ = 0.03", find(30, 0.03, pressure=1e-5), find(30, 0.03)),
        ("e_n = 0.2 / 0.5, Gamma = 10, A~ = 0.03", find(10, 0.03, restitution=0.2), find(10, 0.03)),
        ("e_n = 0.2 / 0.5, Gamma = 30, A~ = 0.03", find(30, 0.03, restitution=0.2), find(30, 0.03)),
        ("I_wall = 1e-3 / 1e-2, Gamma = 10, A~ = 0.01", find(10, 0.01, I_wall=1e-3), find(10, 0.01)),
        ("I_wall = 1e-3 / 1e-2, Gamma = 10, A~ = 0.1", find(10, 0.1, I_wall=1e-3), find(10, 0.1)),
        ("I_wall = 1e-3 / 1e-2, Gamma = 30, A~ = 0.03", find(30, 0.03, I_wall=1e-3), find(30, 0.03))):
    if changed is None or reference is None:
        continue
    pair = dict(label=label, points=[changed["name"][:5], reference["name"][:5]],
                Theta0_ratio=changed["exponential"]["Theta0"] / reference["exponential"]["Theta0"],
                wall_layer_ratio=changed["theta_wall_layer"] / reference["theta_wall_layer"],
                mu_wall=[changed["mu_wall"], reference["mu_wall"]])
    for fit in ("exponential", "exponential_plateau"):
        a, b = changed[fit], reference[fit]
        if a["ok"] and b["ok"]:
            q = a["z0"] / b["z0"]
            pair[fit] = dict(z0=[a["z0"], b["z0"]], ratio=q, ratio_error=q * math.hypot(a["z0_error"] / a["z0"],
                                                                                        b["z0_error"] / b["z0"]))
    out["z0_pairs"].append(pair)
json.dump(out, sys.stdout, indent=1, default=float)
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
