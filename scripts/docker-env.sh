#!/usr/bin/env bash
# Makes Docker usable for the image test on a machine like the project's (Debian 12, root, no
# image registry): sourced, it sets DOCKER_HOST to a running engine and makes sure the base images
# debian:bookworm and debian:bookworm-slim exist.
#
#   . scripts/docker-env.sh && docker_env_up   # 0 ready; 77 Docker cannot run here (why on stderr)
#   docker_env_down                            # stops the engine docker_env_up started, if any
#
# An engine that answers already (DOCKER_HOST, or the default socket) is used as it is. Else, as
# root with Debian's docker.io installed, it starts `dockerd --iptables=false` with the overlay2
# storage driver and a data root under CDKF_DOCKER_ROOT (default /var/tmp/cdkf-docker), and stops
# it in docker_env_down. Missing base images are made with debootstrap (--variant=minbase
# bookworm, from the Debian mirror apt uses here) plus the official images' apt settings, and the
# -slim one without docs, man pages and locales; their tarballs are cached in
# CDKF_DOCKER_CACHE (default /var/cache/cdkf-docker), so a machine makes them once.
CDKF_DOCKER_ROOT="${CDKF_DOCKER_ROOT:-/var/tmp/cdkf-docker}"
CDKF_DOCKER_CACHE="${CDKF_DOCKER_CACHE:-/var/cache/cdkf-docker}"
_cdkf_dockerd_pid=""

_docker_skip() { echo "docker-env: $*" >&2; return 77; }

_docker_mirror() {
  local m
  m="$(grep -hoE '^(URIs:|deb) +https?://[^ ]+' /etc/apt/sources.list /etc/apt/sources.list.d/* \
        2>/dev/null | grep -m1 -E 'debian/?$' | awk '{print $2}')"
  echo "${m:-http://deb.debian.org/debian}"
}

# Makes the tarballs of both bases in the cache (a debootstrap, about 2.5 minutes).
_docker_make_bases() {
  local mirror root
  mirror="$(_docker_mirror)"
  command -v debootstrap > /dev/null || { _docker_skip "debootstrap is not installed"; return; }
  mkdir -p "$CDKF_DOCKER_CACHE"
  root="$(mktemp -d)"
  echo "docker-env: debootstrap --variant=minbase bookworm from $mirror (once per machine)" >&2
  if ! debootstrap --variant=minbase bookworm "$root" "$mirror" > "$CDKF_DOCKER_CACHE/debootstrap.log" 2>&1; then
    rm -rf "$root"
    _docker_skip "debootstrap failed: $(tail -n 3 "$CDKF_DOCKER_CACHE/debootstrap.log")"
    return
  fi
  # The official images' apt settings: no caches or translations kept, sources with updates.
  cat > "$root/etc/apt/apt.conf.d/docker-clean" <<'APT'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
APT
  echo 'Acquire::Languages "none";' > "$root/etc/apt/apt.conf.d/docker-no-languages"
  echo 'Apt::AutoRemove::SuggestsImportant "false";' \
    > "$root/etc/apt/apt.conf.d/docker-autoremove-suggests"
  rm -f "$root/etc/apt/sources.list"
  cat > "$root/etc/apt/sources.list.d/debian.sources" <<SRC
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
  rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb
  tar -C "$root" -c . > "$CDKF_DOCKER_CACHE/bookworm.tar"
  rm -rf "$root"/usr/share/doc/* "$root"/usr/share/man/* "$root"/usr/share/info/*
  find "$root/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} +
  tar -C "$root" -c . > "$CDKF_DOCKER_CACHE/bookworm-slim.tar"
  rm -rf "$root"
}

docker_env_up() {
  command -v docker > /dev/null || { _docker_skip "no docker client (Debian's docker.io)"; return; }
  # An engine this script started before (another test of this machine) is reused.
  if ! docker info > /dev/null 2>&1 && [ -S "$CDKF_DOCKER_ROOT/docker.sock" ] &&
     DOCKER_HOST="unix://$CDKF_DOCKER_ROOT/docker.sock" docker info > /dev/null 2>&1; then
    export DOCKER_HOST="unix://$CDKF_DOCKER_ROOT/docker.sock"
  fi
  if ! docker info > /dev/null 2>&1; then
    [ "$(id -u)" = 0 ] || { _docker_skip "no Docker engine answers, and starting one needs root"; return; }
    command -v dockerd > /dev/null || { _docker_skip "no Docker engine (dockerd) installed"; return; }
    mkdir -p "$CDKF_DOCKER_ROOT"
    export DOCKER_HOST="unix://$CDKF_DOCKER_ROOT/docker.sock"
    dockerd --iptables=false --storage-driver=overlay2 --data-root "$CDKF_DOCKER_ROOT/data" \
      --exec-root "$CDKF_DOCKER_ROOT/exec" --pidfile "$CDKF_DOCKER_ROOT/docker.pid" \
      --host "$DOCKER_HOST" > "$CDKF_DOCKER_ROOT/dockerd.log" 2>&1 &
    _cdkf_dockerd_pid=$!
    local up=0
    for _ in $(seq 1 60); do
      if docker info > /dev/null 2>&1; then up=1; break; fi
      kill -0 "$_cdkf_dockerd_pid" 2> /dev/null || break
      sleep 0.5
    done
    if [ "$up" != 1 ]; then
      local why
      why="$(tail -n 3 "$CDKF_DOCKER_ROOT/dockerd.log")"
      docker_env_down
      _docker_skip "dockerd did not start: $why"
      return
    fi
  fi
  local tag
  for tag in bookworm bookworm-slim; do
    docker image inspect "debian:$tag" > /dev/null 2>&1 && continue
    [ -s "$CDKF_DOCKER_CACHE/$tag.tar" ] || _docker_make_bases || return
    docker import - "debian:$tag" < "$CDKF_DOCKER_CACHE/$tag.tar" > /dev/null \
      || { _docker_skip "docker import of debian:$tag failed"; return; }
  done
  return 0
}

docker_env_down() {
  if [ -n "$_cdkf_dockerd_pid" ]; then
    kill -TERM "$_cdkf_dockerd_pid" 2> /dev/null || true
    wait "$_cdkf_dockerd_pid" 2> /dev/null || true
    _cdkf_dockerd_pid=""
  fi
}
