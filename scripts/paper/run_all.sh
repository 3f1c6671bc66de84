#!/bin/sh
# Runs every paper-reproduction script; outputs go to out/paper/ and the
# tables to out/paper/<name>.log. Run from the repository root:
#   sh scripts/paper/run_all.sh            (methods as each script defaults)
#   METHODS_FIG7="A B C D" HDMR_METHOD=D sh scripts/paper/run_all.sh
set -e
cd "$(dirname "$0")/../.."
[ -n "$SKIP_BUILD" ] || cargo build --release
P=target/release/penumbra
mkdir -p out/paper
METHODS_FIG7=${METHODS_FIG7:-"A B"}
HDMR_METHOD=${HDMR_METHOD:-B}
FIG8_METHOD=${FIG8_METHOD:-B}
run() {
    name=$1; shift
    echo "== $name $*"
    start=$(date +%s)
    $P run -q "scripts/paper/$name.rhai" "$@" | tee "out/paper/$name.log"
    echo "($name: $(( $(date +%s) - start )) s)" | tee -a "out/paper/$name.log"
}
run fig4_subdivision
run fig3_convergence
# shellcheck disable=SC2086
run fig6_fig7_exhibit $METHODS_FIG7
run fig8_meshing "$FIG8_METHOD"
run fig9_table3 "$HDMR_METHOD"
