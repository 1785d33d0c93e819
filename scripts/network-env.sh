# Sourced by the scripts that train or score the network (train-mobile.sh, train-pretrained.sh,
# ablate-network.sh), from the checkout's root: builds the release `gyrofuse` (exported as
# GYROFUSE_BIN, which the Python package runs for the gyro fields) and the Python environment,
# and defines PY (`python -m gyrofuse_py` of this checkout) and step (a heading in the log).
VENV=target/python-venv
PY() { PYTHONPATH=model/python PYTHONDONTWRITEBYTECODE=1 "$VENV/bin/python" -m gyrofuse_py "$@"; }
step() { printf '\n==> %s\n' "$*"; }

step "building gyrofuse (release) and the Python environment"
cargo build --release -q -p gyrofuse-cli --bin gyrofuse --locked
export GYROFUSE_BIN="$PWD/target/release/gyrofuse"
./scripts/setup.sh --fast
