#!/usr/bin/env bash
# The crates.io crates this workspace builds with a fix of ours (Cargo.toml's
# [patch.crates-io]): each is the published .crate, checked against its crates.io
# checksum, unpacked into patches/<crate>-<version>/ (git-ignored) and patched with
# patches/<crate>-<version>-*.patch. Idempotent: a tree whose stamp matches the patches is
# left alone. Run by scripts/setup.sh; patches/README.md says what each patch fixes.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
log() { printf '[setup] %s\n' "$*" >&2; }

# crate version sha256-of-the-.crate (crates.io's, as Cargo.lock recorded it unpatched)
crates=(
  "rustdds 0.15.1 42683a88b9dc025d7d45771b88d20846443b4901ec4b045ca78b8dd316ab616f"
  "ros2-client 0.12.1 1fe08f96d441e37bffbfa487f3feebbdc5952ee6db2edc7861592913328f7031"
)

cargo_home=${CARGO_HOME:-$HOME/.cargo}
# the .crate in cargo's registry cache (any index), or nothing
find_crate() {
  local f
  for f in "$cargo_home"/registry/cache/*/"$name-$version.crate"; do
    [ -f "$f" ] && { echo "$f"; return; }
  done
}
for entry in "${crates[@]}"; do
  read -r name version sum <<<"$entry"
  dir="$here/patches/$name-$version"
  patch_files=("$here/patches/$name-$version"-*.patch)
  want=$(cat "${patch_files[@]}" | sha256sum | cut -d' ' -f1)
  if [ "$(cat "$dir/.m2v-patched" 2>/dev/null)" = "$want" ]; then
    continue
  fi
  crate_file=$(find_crate)
  if [ -z "$crate_file" ]; then
    # cargo downloads it, through whatever registry configuration the user has
    log "downloading $name $version from crates.io (cargo fetch)"
    tmp=$(mktemp -d)
    mkdir -p "$tmp/src"
    printf '[package]\nname = "m2v-fetch"\nversion = "0.0.0"\nedition = "2021"\n[dependencies]\n%s = "=%s"\n' \
      "$name" "$version" > "$tmp/Cargo.toml"
    : > "$tmp/src/lib.rs"
    (cd "$tmp" && CARGO_TARGET_DIR="$tmp/target" cargo fetch --quiet)
    rm -rf "$tmp"
    crate_file=$(find_crate)
    [ -n "$crate_file" ] || { log "cargo fetch did not leave $name-$version.crate in $cargo_home/registry/cache"; exit 1; }
  fi
  got=$(sha256sum "$crate_file" | cut -d' ' -f1)
  if [ "$got" != "$sum" ]; then
    log "$crate_file: sha256 $got, crates.io's is $sum: not patching it"
    exit 1
  fi
  log "patching $name $version into $dir (${patch_files[*]##*/})"
  work=$(mktemp -d "$here/patches/.work.XXXXXX")
  tar -xzf "$crate_file" -C "$work"
  for p in "${patch_files[@]}"; do
    patch --quiet --forward -p1 -d "$work/$name-$version" < "$p"
  done
  echo "$want" > "$work/$name-$version/.m2v-patched"
  rm -rf "$dir"
  mv "$work/$name-$version" "$dir"
  rmdir "$work"
done
