#!/usr/bin/env bash
# Peer comparison: penumbra vs Mitsuba 3 (issue 7 item 4). One command:
#   tools/peers/run.sh [SCENE ...]      (default: simple cornell gallery)
# Env: VENV (/work/venv-peers), SIZE (256), SAMPLES (penumbra samples/pixel, 4),
#      REF_SECONDS (150, per reference), VARIANT (auto: llvm_ad_rgb, else scalar_rgb),
#      SKIP_BUILD=1, SKIP_EXPORT=1. Outputs go to out/peers/ (not committed).
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=${VENV:-/work/venv-peers}
SIZE=${SIZE:-256}
SAMPLES=${SAMPLES:-4}
REF_SECONDS=${REF_SECONDS:-150}
SCENES=("$@")
[ ${#SCENES[@]} -eq 0 ] && SCENES=(simple cornell gallery)
OUT=out/peers
mkdir -p "$OUT"

if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q mitsuba numpy pillow
fi

# Mitsuba's LLVM backend (Dr.Jit) needs libLLVM >= 16: Debian 12's default
# libLLVM-15 fails in code generation ("Cannot select: fminimum").
find_llvm() {
    ls /usr/lib/x86_64-linux-gnu/libLLVM.so.{21,20,19,18,17,16}* \
       /usr/lib/x86_64-linux-gnu/libLLVM-{21,20,19,18,17,16}.so* 2>/dev/null | head -1 || true
}
LLVM=$(find_llvm)
if [ -z "$LLVM" ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null 2>&1 || true
    LLVM=$(find_llvm)
fi
VARIANT_ARGS=()
if [ -n "${VARIANT:-}" ]; then
    VARIANT_ARGS=(--variant "$VARIANT")
elif [ -n "$LLVM" ]; then
    export DRJIT_LIBLLVM_PATH="$LLVM"
else
    echo "no libLLVM >= 16: using scalar_rgb" >&2
    VARIANT_ARGS=(--variant scalar_rgb)
fi

[ "${SKIP_BUILD:-}" = 1 ] || cargo build --release -q
if [ "${SKIP_EXPORT:-}" != 1 ]; then
    for s in "${SCENES[@]}"; do
        target/release/penumbra -q --out "$OUT/$s" run tools/peers/export_scene.rhai "$s" "$SIZE" "$SAMPLES"
    done
fi
"$VENV/bin/python" tools/peers/mitsuba_compare.py "$OUT" "${SCENES[@]}" \
    --ref-seconds "$REF_SECONDS" "${VARIANT_ARGS[@]}" 2>&1 | grep -v '^  *0x' | tee "$OUT/compare.log"
