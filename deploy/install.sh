#!/usr/bin/env bash
# Install leeway on a companion computer: the binary, the systemd unit, the config, the mission
# and its policy. See deploy/README.md.
#
#   deploy/install.sh [--prefix DIR] [--binary PATH] [--keep-config] [--no-user] MISSION POLICY
#
# Puts in place (paths under --prefix, default /):
#   usr/local/bin/leeway                  the binary (0755)
#   etc/systemd/system/leeway.service     the unit (0644)
#   etc/leeway/leeway.toml                the example config (0640), never overwritten
#   etc/leeway/signing.key                a new MAVLink 2 signing key (0640, group leeway), made
#                                         only when there is none (never replaced)
#   etc/leeway/signing.passphrase         the passphrase it is the SHA-256 of (0600, root only):
#                                         what MAVProxy's `signing setup` and QGroundControl take
#   etc/leeway/mission.toml               the mission (0644), plus its raster terrain file
#   var/lib/leeway/mission.policy         the policy (0644)
#   usr/local/share/doc/leeway/README.md  deploy/README.md
#
# Every check runs before anything is written: a missing or unreadable input, a mission whose
# raster is missing, a policy that does not match the mission (checked with the binary itself
# when it runs on this machine), or an existing config all stop the install with nothing
# changed. An existing /etc/leeway/leeway.toml is refused (exit 1) unless --keep-config is given,
# which keeps it untouched and installs everything else (an upgrade). Each file is written to a
# temporary name in its own directory and renamed into place, so no file is ever half-written.
#
# The `leeway` system user is created when missing, only when installing to / (--no-user skips
# it); under another prefix (an image being staged, a test) ownership is left alone.
#
# Exit codes: 0 installed, 1 refused (a check failed; nothing written), 2 bad arguments.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"

usage() {
    echo "usage: deploy/install.sh [--prefix DIR] [--binary PATH] [--keep-config] [--no-user] MISSION POLICY"
}
die() { # exit code, message
    local code="$1"
    shift
    printf 'install.sh: %s\n' "$*" >&2
    exit "$code"
}

prefix=/
binary="$repo/target/release/leeway"
keep_config=0
make_user=1
positional=()
while (($#)); do
    case "$1" in
    --prefix)
        (($# >= 2)) || die 2 "--prefix needs a directory"
        prefix="$2"
        shift 2
        ;;
    --prefix=*)
        prefix="${1#--prefix=}"
        shift
        ;;
    --binary)
        (($# >= 2)) || die 2 "--binary needs a path"
        binary="$2"
        shift 2
        ;;
    --binary=*)
        binary="${1#--binary=}"
        shift
        ;;
    --keep-config)
        keep_config=1
        shift
        ;;
    --no-user)
        make_user=0
        shift
        ;;
    -h | --help)
        usage
        exit 0
        ;;
    --)
        shift
        positional+=("$@")
        break
        ;;
    -*) die 2 "unknown option $1 (expected --prefix, --binary, --keep-config, --no-user)" ;;
    *)
        positional+=("$1")
        shift
        ;;
    esac
done
((${#positional[@]} == 2)) || die 2 "expected MISSION POLICY, got ${#positional[@]} argument(s); $(usage)"
mission="${positional[0]}"
policy="${positional[1]}"
[[ -n "$prefix" ]] || die 2 "--prefix must not be empty"

# ---- checks: nothing is written before all of them pass ----
[[ -d "$prefix" ]] || die 1 "prefix $prefix is not a directory"
prefix="$(cd "$prefix" && pwd)"
root="${prefix%/}" # "" for /

[[ -f "$binary" ]] || die 1 "binary $binary does not exist (build it with cargo build --release, or deploy/cross-build.sh TARGET, and pass --binary)"
[[ "$(head -c 4 "$binary" | od -An -c | tr -d ' ')" == '177ELF' ]] || die 1 "binary $binary is not an ELF executable"
[[ -r "$mission" && -f "$mission" ]] || die 1 "mission $mission is not a readable file"
[[ -r "$policy" && -f "$policy" ]] || die 1 "policy $policy is not a readable file"
for f in leeway.service leeway.toml README.md; do
    [[ -r "$here/$f" ]] || die 1 "$here/$f is missing from the deploy directory"
done

# A raster mission names its terrain file in [terrain] `file = "..."`, relative to the mission.
raster="$(awk '
    /^[[:space:]]*\[/ { section = $0; gsub(/[[:space:]\[\]]/, "", section) }
    section == "terrain" && /^[[:space:]]*file[[:space:]]*=/ {
        line = $0; sub(/^[^=]*=[[:space:]]*/, "", line)
        q = substr(line, 1, 1); line = substr(line, 2); sub(q ".*$", "", line); print line; exit
    }' "$mission")"
raster_src=""
if [[ -n "$raster" ]]; then
    case "$raster" in
    /*) die 1 "mission $mission names an absolute terrain file $raster; make it relative to the mission so it can be installed beside it" ;;
    *..*) die 1 "mission $mission names terrain file $raster outside its directory (..); copy it beside the mission" ;;
    esac
    raster_src="$(dirname "$mission")/$raster"
    [[ -r "$raster_src" && -f "$raster_src" ]] || die 1 "terrain file $raster_src named by mission $mission is not a readable file"
fi

# The policy must have been planned for this mission. The daemon checks this again at start,
# but finding out on the airfield is too late: check now when the binary runs here.
if "$binary" --version >/dev/null 2>&1; then
    if ! out="$("$binary" policy info "$policy" --mission "$mission" 2>&1)"; then
        die 1 "policy $policy does not fit mission $mission: $out"
    fi
else
    echo "note: $binary does not run on this machine ($(uname -m)); the policy/mission digest is checked by the daemon at start"
fi

config_dst="$root/etc/leeway/leeway.toml"
install_config=1
if [[ -e "$config_dst" ]]; then
    if ((keep_config)); then
        install_config=0
    else
        die 1 "refusing to overwrite the existing config $config_dst (edit it in place, or pass --keep-config to install everything else and keep it)"
    fi
fi

is_root=0
[[ "$(id -u)" == 0 ]] && is_root=1
create_user=0
if ((make_user)) && [[ -z "$root" ]]; then
    ((is_root)) || die 1 "installing to / needs root (or use --prefix DIR --no-user to stage files)"
    if ! id -u leeway >/dev/null 2>&1; then
        command -v useradd >/dev/null || die 1 "useradd not found; create the leeway user by hand or pass --no-user"
        create_user=1
    fi
fi

# ---- install ----
# put SRC DST MODE: copy to a temporary name in DST's directory, set the mode, rename.
put() {
    local src="$1" dst="$2" mode="$3" tmp
    mkdir -p "$(dirname "$dst")"
    tmp="$(mktemp "$(dirname "$dst")/.$(basename "$dst").XXXXXX")"
    if ! { cp "$src" "$tmp" && chmod "$mode" "$tmp" && mv -f "$tmp" "$dst"; }; then
        rm -f "$tmp"
        die 1 "writing $dst failed"
    fi
    echo "installed $dst"
}

if ((create_user)); then
    getent group dialout >/dev/null || groupadd --system dialout
    useradd --system --user-group --no-create-home --home-dir /var/lib/leeway \
        --shell /usr/sbin/nologin --groups dialout leeway
    echo "created system user leeway (group dialout)"
elif ((make_user)) && [[ -n "$root" ]]; then
    echo "skipping the leeway user under prefix $prefix (create it on the target: useradd --system --user-group --groups dialout leeway)"
fi

mkdir -p "$root/etc/leeway" "$root/var/lib/leeway" "$root/var/log/leeway"
chmod 0755 "$root/etc/leeway"
chmod 0750 "$root/var/lib/leeway" "$root/var/log/leeway"

put "$binary" "$root/usr/local/bin/leeway" 0755
put "$here/leeway.service" "$root/etc/systemd/system/leeway.service" 0644
put "$here/README.md" "$root/usr/local/share/doc/leeway/README.md" 0644
put "$mission" "$root/etc/leeway/mission.toml" 0644
if [[ -n "$raster_src" ]]; then
    put "$raster_src" "$root/etc/leeway/$raster" 0644
fi
put "$policy" "$root/var/lib/leeway/mission.policy" 0644
if ((install_config)); then
    put "$here/leeway.toml" "$config_dst" 0640
else
    echo "kept the existing config $config_dst"
fi

# The ground link is signed by default: a key made here, once. MAVProxy (`signing setup WORD`)
# and QGroundControl take a passphrase and use its SHA-256 as the key, so the key is made that
# way: a random passphrase (no spaces: MAVProxy takes the first word), the key its SHA-256 in
# hex (what `leeway fly` and pymavlink read).
key_dst="$root/etc/leeway/signing.key"
pass_dst="$root/etc/leeway/signing.passphrase"
made_key=0
if [[ -e "$key_dst" ]]; then
    echo "kept the existing signing key $key_dst"
else
    command -v sha256sum >/dev/null || die 1 "sha256sum not found (coreutils): cannot make the signing key"
    keytmp="$(mktemp -d)"
    passphrase="$(head -c 18 /dev/urandom | base64 | tr '+/' 'xy')"
    printf '%s' "$passphrase" >"$keytmp/signing.passphrase"
    printf '%s\n' "$(printf '%s' "$passphrase" | sha256sum | cut -d' ' -f1)" >"$keytmp/signing.key"
    put "$keytmp/signing.passphrase" "$pass_dst" 0600
    put "$keytmp/signing.key" "$key_dst" 0640
    rm -rf "$keytmp"
    made_key=1
fi

# The service reads the config and the key through its group and owns its state and log
# directories.
if ((is_root)) && id -u leeway >/dev/null 2>&1 && [[ -z "$root" ]]; then
    chgrp leeway "$config_dst" "$key_dst"
    chown leeway:leeway "$root/var/lib/leeway" "$root/var/log/leeway"
fi

if [[ -z "$root" ]] && command -v systemctl >/dev/null && [[ -d /run/systemd/system ]]; then
    systemctl daemon-reload
fi
if ((made_key)); then
    cat <<EOF
made a MAVLink 2 signing key for the ground link: $key_dst
  its passphrase (kept in $pass_dst, readable by root only): $passphrase
  MAVProxy:        mavproxy.py --master=udpout:COMPANION_IP:14551 --mav20, then
                   signing setup $passphrase
  QGroundControl:  Application Settings > MAVLink > MAVLink 2 Signing: enter the passphrase
                   (QGroundControl keys the link with its SHA-256, as MAVProxy does)
  pymavlink:       MAVLINK20=1; conn.setup_signing(bytes.fromhex(open("signing.key").read().strip()),
                   sign_outgoing=True), with signing.key copied to the ground computer
  Without the key the ground station's commands are dropped; leeway fly refuses an unsigned
  ground link off this computer unless allow_unsigned_gcs = true (deploy/README.md, section 2).
EOF
fi
echo "done. Edit $config_dst (fc, gcs), then: systemctl enable --now leeway"
