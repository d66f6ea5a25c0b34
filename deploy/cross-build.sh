#!/usr/bin/env bash
# Cross-build `leeway` and `leeway-sitl` in release mode for a companion computer.
#
#   deploy/cross-build.sh [--dry-run] [--only BIN] TARGET
#
# TARGET is aarch64-unknown-linux-gnu (Raspberry Pi 3/4/5 or Jetson on a 64-bit OS) or
# armv7-unknown-linux-gnueabihf (32-bit Raspberry Pi OS). The binaries land in
# ${CARGO_TARGET_DIR:-target}/TARGET/release/, and the script fails unless `readelf -h` says
# they are ELF executables for TARGET's machine.
#
# Toolchain: Debian's own Rust (packages rustc-web, cargo-web: /usr/bin/rustc, /usr/bin/cargo,
# 1.96 on bookworm-security) with its multiarch standard libraries (libstd-rust-web-dev:arm64 /
# :armhf) and the Debian cross linkers (gcc-aarch64-linux-gnu / gcc-arm-linux-gnueabihf). rustup
# is not needed and not used: it cannot fetch other targets' std offline. Whatever is missing is
# installed with dpkg --add-architecture and apt-get (root needed then); when everything is in
# place the script installs nothing, so running it again only rebuilds what changed.
#
# When qemu-user is installed, both binaries are also run once under emulation (`leeway check` on
# the bundled paper mission), which catches a wrong sysroot or a missing shared library.
#
# --only leeway (or leeway-sitl) builds and checks that one binary: what deploy/fly-under-qemu.sh
# needs, since the SITL it flies against runs natively.
#
# --dry-run prints the packages and the build command for TARGET and exits without installing
# or building. Exit codes: 0 built and checked, 1 the build or the check failed, 2 bad arguments.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"

die() { # exit code, message
    local code="$1"
    shift
    printf 'cross-build.sh: %s\n' "$*" >&2
    exit "$code"
}
usage() { echo "usage: deploy/cross-build.sh [--dry-run] [--only leeway|leeway-sitl] aarch64-unknown-linux-gnu|armv7-unknown-linux-gnueabihf"; }

dry_run=0
targets=()
bins=(leeway leeway-sitl)
only_next=0
for a in "$@"; do
    if ((only_next)); then
        case "$a" in
        leeway | leeway-sitl) bins=("$a") ;;
        *) die 2 "--only $a: expected leeway or leeway-sitl" ;;
        esac
        only_next=0
        continue
    fi
    case "$a" in
    --dry-run) dry_run=1 ;;
    --only) only_next=1 ;;
    -h | --help)
        usage
        exit 0
        ;;
    -*) die 2 "unknown option $a; $(usage)" ;;
    *) targets+=("$a") ;;
    esac
done
((only_next == 0)) || die 2 "--only needs a binary name (leeway or leeway-sitl)"
((${#targets[@]} == 1)) || die 2 "expected exactly one TARGET, got ${#targets[@]}; $(usage)"
target="${targets[0]}"

# Per target: Debian architecture, cross gcc (the linker), readelf's Machine, ELF class.
case "$target" in
aarch64-unknown-linux-gnu)
    deb_arch=arm64
    gcc=aarch64-linux-gnu-gcc
    machine="AArch64"
    class="ELF64"
    qemu="qemu-aarch64"
    loader="ld-linux-aarch64.so.1"
    ;;
armv7-unknown-linux-gnueabihf)
    deb_arch=armhf
    gcc=arm-linux-gnueabihf-gcc
    machine="ARM"
    class="ELF32"
    qemu="qemu-arm"
    loader="ld-linux-armhf.so.3"
    ;;
*) die 2 "unknown target '$target' (expected aarch64-unknown-linux-gnu or armv7-unknown-linux-gnueabihf)" ;;
esac
gcc_pkg="gcc-${gcc%-gcc}"
packages=(rustc-web cargo-web "libstd-rust-web-dev:$deb_arch" "$gcc_pkg" "libc6-dev-$deb_arch-cross" binutils file)

rustc=/usr/bin/rustc
cargo=/usr/bin/cargo
env_upper="$(echo "$target" | tr 'a-z-' 'A-Z_')"
env_lower="$(echo "$target" | tr '-' '_')"
build_env=(
    "RUSTC=$rustc"
    "RUSTDOC=/usr/bin/rustdoc"
    "CARGO_TARGET_${env_upper}_LINKER=$gcc"
    "CC_${env_lower}=$gcc"
)
build_cmd=("$cargo" build --release --locked --target "$target")
for bin in "${bins[@]}"; do
    build_cmd+=(-p "$bin" --bin "$bin")
done

if ((dry_run)); then
    echo "target    $target (Debian $deb_arch, readelf Machine $machine, $class)"
    echo "packages  ${packages[*]}"
    echo "build     ${build_env[*]} ${build_cmd[*]}"
    exit 0
fi

# ---- toolchain: install only what is missing ----
have_toolchain() {
    [[ -x "$rustc" && -x "$cargo" ]] &&
        [[ -d "$("$rustc" --print sysroot)/lib/rustlib/$target/lib" ]] &&
        command -v "$gcc" >/dev/null && command -v readelf >/dev/null && command -v file >/dev/null
}
if ! have_toolchain; then
    [[ "$(id -u)" == 0 ]] || die 1 "the $target toolchain is missing and installing it needs root: apt-get install ${packages[*]}"
    if ! dpkg --print-foreign-architectures | grep -qx "$deb_arch"; then
        dpkg --add-architecture "$deb_arch"
    fi
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${packages[@]}"
    have_toolchain || die 1 "the $target toolchain is still incomplete after apt-get install ${packages[*]}"
fi
echo "toolchain $("$rustc" --version), linker $gcc"

# ---- build ----
cd "$repo"
(export "${build_env[@]}" && "${build_cmd[@]}") || die 1 "cargo build for $target failed"

# ---- check the architecture of what was built ----
out="${CARGO_TARGET_DIR:-$repo/target}/$target/release"
for bin in "${bins[@]}"; do
    f="$out/$bin"
    [[ -f "$f" ]] || die 1 "$f was not built"
    header="$(readelf -h "$f")" || die 1 "readelf cannot read $f"
    grep -q "Class:[[:space:]]*$class" <<<"$header" || die 1 "$f is not $class: $(grep Class: <<<"$header")"
    grep -Eq "Machine:[[:space:]]+${machine}[[:space:]]*\$" <<<"$header" ||
        die 1 "$f is not built for $machine: $(grep Machine: <<<"$header")"
    grep -q "Type:[[:space:]]*\(EXEC\|DYN\)" <<<"$header" || die 1 "$f is not an executable: $(grep Type: <<<"$header")"
    stripped="$(mktemp)"
    "${gcc%-gcc}-strip" -o "$stripped" "$f"
    printf '%-12s %s\n  %s\n  size %s bytes, stripped %s bytes\n' "$bin" "$f" "$(file -b "$f")" \
        "$(stat -c %s "$f")" "$(stat -c %s "$stripped")"
    rm -f "$stripped"
done

# ---- smoke run under user-mode emulation, when it is installed (apt-get install qemu-user) ----
if command -v "$qemu" >/dev/null; then
    # The root qemu-user runs the binary in: with Debian's multiarch libc6:$deb_arch installed
    # (libstd-rust-web-dev:$deb_arch pulls it in) it must be /, whose loader matches the libc
    # that loader then finds in /lib/${gcc%-gcc}; the cross toolchain's own older glibc in
    # /usr/${gcc%-gcc} mixed with it hangs in the first pthread_create (qemu 7.2, glibc
    # 2.36-8cross1 loader with the 2.36-9+deb12u15 libc: every command, since leeway starts its
    # log thread first).
    if [[ -e "/lib/$loader" ]]; then sysroot=/; else sysroot="/usr/${gcc%-gcc}"; fi
    for bin in "${bins[@]}"; do
        case "$bin" in
        leeway)
            timeout 600 "$qemu" -L "$sysroot" "$out/leeway" --version || die 1 "$out/leeway does not run under $qemu"
            timeout 600 "$qemu" -L "$sysroot" "$out/leeway" check "$repo/mission/paper-hills.toml" >/dev/null ||
                die 1 "$out/leeway check mission/paper-hills.toml failed under $qemu"
            echo "smoke run under $qemu: leeway --version, leeway check mission/paper-hills.toml: ok"
            ;;
        leeway-sitl)
            timeout 600 "$qemu" -L "$sysroot" "$out/leeway-sitl" --help >/dev/null || die 1 "$out/leeway-sitl does not run under $qemu"
            echo "smoke run under $qemu: leeway-sitl --help: ok"
            ;;
        esac
    done
else
    echo "smoke run skipped: $qemu not installed (apt-get install qemu-user)"
fi
