#!/usr/bin/env bash
# Compile-checks the Java side of android-shim against a real android.jar (API 23) and runs the
# host tests of its plain Java parts on the JVM. Exits non-zero on any failure.
#
#   1. fetches android.jar (scripts/android-jar.sh; cached under target/android-sdk/)
#   2. a probe that uses an API 28 key must NOT compile: proof that the jar is API 23
#   3. every class under android-shim/java/src/main/java (dev.gyrofuse and
#      dev.gyrofuse.android) compiled as Java 8 with android.jar as the boot class path, so
#      java.* is Android 23's too (-Xlint:all -Werror)
#   4. the classes that import no android.* plus the tests of src/test/java/dev/gyrofuse/android
#      compiled for the host (--release 8, -Xlint:all -Werror); a plain class that reaches for an
#      Android type fails here
#   5. each *Test main of dev.gyrofuse.android run with java (they load no native library)
#   6. EngineParityCheck: the Camera2-path configuration against the Mi CC9 profile's, through
#      libgyrofuse (gyrofuse-ffi with the jni feature, built into target/android-java-cargo/ so
#      the main target folder's cache is not spoiled); GYROFUSE_SKIP_NATIVE=1 skips it
#
# Needs a JDK (javac 11 or later; Debian bookworm's 17) and, the first time, apt-get access to a
# Debian mirror. Outputs go to target/android-java/.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

src=android-shim/java/src/main/java
tests=android-shim/java/src/test/java/dev/gyrofuse/android
out=target/android-java
rm -rf "$out"
mkdir -p "$out/android-classes" "$out/host-classes" "$out/probe/src" "$out/probe/classes"

step "android.jar (API 23)"
jar="$(./scripts/android-jar.sh)"
echo "$jar"

# -Xlint:-options: a JDK newer than 17 notes that source 8 is old; that is not about the code.
android_javac=(javac -source 8 -target 8 -bootclasspath "$jar" -encoding UTF-8 -Xlint:all -Xlint:-options -Werror)

step "the compile check is against API 23: an API 28 key must be refused"
cat >"$out/probe/src/Probe.java" <<'EOF'
class Probe {
    Object key = android.hardware.camera2.CameraCharacteristics.LENS_DISTORTION;
}
EOF
if "${android_javac[@]}" -d "$out/probe/classes" "$out/probe/src/Probe.java" >"$out/probe/log" 2>&1; then
    echo "FAIL: LENS_DISTORTION (API 28) compiled against $jar" >&2
    exit 1
fi
grep -q 'cannot find symbol' "$out/probe/log" || { cat "$out/probe/log" >&2; exit 1; }
echo "refused, as it must be"

step "compile-check dev.gyrofuse and dev.gyrofuse.android against android.jar API 23"
mapfile -t all_main < <(find "$src" -name '*.java' | sort)
"${android_javac[@]}" -d "$out/android-classes" "${all_main[@]}"
echo "${#all_main[@]} classes"

step "host build of the plain classes and their tests"
mapfile -t plain_main < <(grep -L -E '^import android\.' "${all_main[@]}")
mapfile -t test_src < <(find "$tests" -name '*.java' | sort)
javac --release 8 -encoding UTF-8 -Xlint:all -Xlint:-options -Werror -d "$out/host-classes" "${plain_main[@]}" "${test_src[@]}"
echo "${#plain_main[@]} plain classes, ${#test_src[@]} test sources"

step "host tests"
status=0
for t in "${test_src[@]}"; do
    name="$(basename "$t" .java)"
    case "$name" in *Test) ;; *) continue ;; esac
    echo "--- dev.gyrofuse.android.$name"
    java -cp "$out/host-classes" "dev.gyrofuse.android.$name" model/cameras/xiaomi-mi-cc9-pro.toml || status=1
done
if [ "$status" != 0 ]; then
    echo "FAIL: a host test failed" >&2
    exit 1
fi

if [ "${GYROFUSE_SKIP_NATIVE:-0}" != 1 ]; then
    step "EngineParityCheck through libgyrofuse (jni feature)"
    cargo build --quiet --locked -p gyrofuse-ffi --lib --features jni --target-dir target/android-java-cargo
    java -Xcheck:jni -Djava.library.path=target/android-java-cargo/debug -cp "$out/host-classes" \
        dev.gyrofuse.android.EngineParityCheck
fi
step "android-shim Java: all checks passed"
