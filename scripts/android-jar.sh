#!/usr/bin/env bash
# Prints the path of a real android.jar (API 23) to compile the Android-facing Java against,
# fetching it first when it is not cached yet.
#
# - $ANDROID_JAR, when set, must name an existing jar (for example an Android SDK's
#   platforms/android-NN/android.jar); it is printed as it is and nothing is fetched.
# - Otherwise the jar comes from Debian's `libandroid-23-java` (bullseye; bookworm dropped it),
#   cached as target/android-sdk/android-23.jar. The package is fetched with `apt-get download`
#   through a private source file and private list and cache folders under
#   target/android-sdk/apt/, so the machine's own apt sources and state are never touched; it
#   works as root or as any user. Apt checks the package against the Debian archive keyring.
# - The mirror is the machine's own Debian mirror (the first `URIs:` of a deb822 entry for
#   suites without "-security" in /etc/apt/sources.list.d/, else /etc/apt/sources.list),
#   falling back to http://deb.debian.org/debian; $GYROFUSE_DEBIAN_MIRROR overrides it.
#
# Idempotent: a second run prints the cached path without any network access. Progress goes to
# stderr, the path alone to stdout:  JAR=$(scripts/android-jar.sh)
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"

# A jar that holds the classes the adapters compile against.
jar_ok() {
    [ -s "$1" ] || return 1
    local listing
    listing="$(unzip -Z1 "$1" 2>/dev/null || jar tf "$1" 2>/dev/null)" || return 1
    grep -qx 'android/hardware/SensorEventListener.class' <<<"$listing" &&
        grep -qx 'android/hardware/camera2/CameraCharacteristics.class' <<<"$listing"
}

if [ -n "${ANDROID_JAR:-}" ]; then
    if ! jar_ok "$ANDROID_JAR"; then
        echo "android-jar.sh: \$ANDROID_JAR=$ANDROID_JAR is not an android.jar" >&2
        exit 1
    fi
    echo "$ANDROID_JAR"
    exit 0
fi

sdk="$root/target/android-sdk"
out="$sdk/android-23.jar"
if jar_ok "$out"; then
    echo "$out"
    exit 0
fi

mirror="${GYROFUSE_DEBIAN_MIRROR:-}"
if [ -z "$mirror" ]; then
    for f in /etc/apt/sources.list.d/*.sources; do
        [ -f "$f" ] || continue
        # deb822 stanzas: take the URIs of the first stanza whose suites are not security ones.
        mirror="$(awk '
            /^[[:space:]]*$/ { if (uris != "" && suites !~ /-security/) { print uris; exit } uris = ""; suites = "" }
            /^URIs:/ { uris = $2 }
            /^Suites:/ { suites = $0 }
            END { if (uris != "" && suites !~ /-security/) print uris }
        ' "$f" | head -n1)"
        [ -n "$mirror" ] && break
    done
fi
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list ]; then
    mirror="$(awk '$1 == "deb" && $3 !~ /-security/ { for (i = 2; i <= NF; i++) if ($i ~ /^https?:/) { print $i; exit } }' \
        /etc/apt/sources.list)"
fi
mirror="${mirror:-http://deb.debian.org/debian}"

keyring=/usr/share/keyrings/debian-archive-keyring.gpg
if [ ! -f "$keyring" ]; then
    echo "android-jar.sh: $keyring is missing (apt-get install debian-archive-keyring)" >&2
    exit 1
fi

apt_dir="$sdk/apt"
mkdir -p "$apt_dir/lists/partial" "$apt_dir/cache/archives/partial" "$apt_dir/state" "$apt_dir/download"
cat >"$apt_dir/bullseye.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bullseye
Components: main
Signed-By: $keyring
EOF

apt_opts=(
    -o "Dir::Etc::sourcelist=$apt_dir/bullseye.sources"
    -o "Dir::Etc::sourceparts=-"
    -o "Dir::State=$apt_dir/state"
    -o "Dir::State::Lists=$apt_dir/lists"
    -o "Dir::Cache=$apt_dir/cache"
    -o "Acquire::Languages=none"
    -o "APT::Get::List-Cleanup=false"
)
if [ "$(id -u)" = 0 ]; then
    # Root's downloads run as the `_apt` user, which cannot write into this checkout.
    apt_opts+=(-o "APT::Sandbox::User=root")
fi

echo "android-jar.sh: fetching libandroid-23-java from $mirror (bullseye)" >&2
apt-get "${apt_opts[@]}" -qq update >&2
(cd "$apt_dir/download" && rm -f libandroid-23-java_*.deb && apt-get "${apt_opts[@]}" -qq download libandroid-23-java >&2)
deb="$(ls "$apt_dir/download"/libandroid-23-java_*.deb)"

extract="$apt_dir/extract"
rm -rf "$extract"
dpkg-deb -x "$deb" "$extract"
jar="$extract/usr/share/java/com.android.android-23.jar"
if ! jar_ok "$jar"; then
    echo "android-jar.sh: $deb holds no usable usr/share/java/com.android.android-23.jar" >&2
    exit 1
fi
# Atomic: a run cut short never leaves a half-written jar under the cached name.
cp "$jar" "$out.tmp"
mv "$out.tmp" "$out"
rm -rf "$extract"
echo "$out"
