#!/bin/sh
# Runs every paper-reproduction script; outputs go to out/paper/ and the
# printed tables to out/paper/<log>.log, then everything is copied into
# docs/results/ (the images, CSVs and logs docs/results.md shows). Run from
# the repository root:
#   sh scripts/paper/run_all.sh
#   METHODS_FIG7="A B" FIG8_METHOD=B HDMR_METHOD=B sh scripts/paper/run_all.sh
# (SKIP_BUILD=1 uses the existing binary; NO_COPY=1 leaves docs/ alone.)
set -e
cd "$(dirname "$0")/../.."
[ -n "$SKIP_BUILD" ] || cargo build --release
P=target/release/penumbra
mkdir -p out/paper
METHODS_FIG7=${METHODS_FIG7:-"A B C D"}
HDMR_METHOD=${HDMR_METHOD:-D}
FIG8_METHOD=${FIG8_METHOD:-D}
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
if [ -z "$NO_COPY" ]; then
    mkdir -p docs/results
    cp out/paper/*.log docs/results/
    for d in fig3 fig3_floating fig3_wall fig4 fig6_fig7 fig8 fig9; do
        [ -d "out/paper/$d" ] && mkdir -p "docs/results/$d" && cp -r "out/paper/$d/." "docs/results/$d/"
    done
fi
