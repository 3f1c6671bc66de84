#!/bin/sh
# Runs every paper-reproduction script; outputs go to out/paper/ and the
# printed tables to out/paper/<log>.log. Run from the repository root:
#   sh scripts/paper/run_all.sh
#   METHODS_FIG7="A B C D" FIG8_METHOD=D HDMR_METHOD=D sh scripts/paper/run_all.sh
# (methods C and D did not finish on the exhibit room in this build, hence
# the B defaults; SKIP_BUILD=1 uses the existing binary.)
set -e
cd "$(dirname "$0")/../.."
[ -n "$SKIP_BUILD" ] || cargo build --release
P=target/release/penumbra
mkdir -p out/paper
METHODS_FIG7=${METHODS_FIG7:-"A B"}
HDMR_METHOD=${HDMR_METHOD:-B}
FIG8_METHOD=${FIG8_METHOD:-B}
# run LOG SCRIPT [ARGS...]
run() {
    log=$1; name=$2; shift 2
    echo "== $name $*"
    start=$(date +%s)
    $P run -q "scripts/paper/$name.rhai" "$@" | tee "out/paper/$log.log"
    echo "($name $*: $(( $(date +%s) - start )) s)" | tee -a "out/paper/$log.log"
}
run fig4_subdivision fig4_subdivision
run fig3_convergence fig3_convergence pyramid
run fig3_convergence_floating fig3_convergence floating
run fig3_convergence_wall fig3_convergence wall
# shellcheck disable=SC2086
run fig6_fig7_exhibit fig6_fig7_exhibit $METHODS_FIG7
run fig8_meshing fig8_meshing "$FIG8_METHOD"
run fig9_table3 fig9_table3 "$HDMR_METHOD"
