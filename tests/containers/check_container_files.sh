#!/usr/bin/env bash
# The container files' cheap checks, for every CI run (scripts/test-containers is the slow,
# full one). CHECK is one of:
#   copy-sources   every COPY source of docker/Dockerfile (not --from a stage) exists in the
#                  checkout and is not excluded by .dockerignore
#   base-image     docker/Dockerfile's default BASE_IMAGE is the public debian:bookworm, and
#                  scripts/test-containers passes its local base (localhost/bookworm-base)
#   compose        docker/compose.yaml and compose.discovery.yaml validate (docker-compose
#                  config -q) and hold the expected services; the twin is given
#                  --allow-host twin and $ISAC_ALLOW_HOST; exit 77 (skipped) without
#                  docker-compose
#   entrypoint     docker/entrypoint's help names every command; readyz refuses a bad port and
#                  fails on a closed one
#   runtime        docker/stage-runtime lays out the image's files from this build: the programs
#                  find every library they load in its lib/ (but libc6's), run from there as
#                  from the build (isac eval prints the same bytes), and every library's Debian
#                  package is listed with its copyright file; exit 77 without a build
#   check_container_files.sh SOURCE_DIR BUILD_DIR CHECK
set -uo pipefail
source_dir="$1" build_dir="$2" check="$3"
cd "$source_dir" || exit 1
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

case "$check" in
  copy-sources)
    sources="$(awk 'toupper($1) == "COPY" && $2 !~ /^--from=/ { for (i = 2; i < NF; ++i) if ($i !~ /^--/) print $i }' docker/Dockerfile)"
    [ -n "$sources" ] || fail "docker/Dockerfile: no COPY instruction found"
    for s in $sources; do
      if [ "$s" = . ]; then continue; fi
      [ -e "$s" ] || fail "docker/Dockerfile: COPY source $s does not exist in the checkout"
      top="${s%%/*}"
      if grep -q -x -F -e "$top" -e "$s" .dockerignore; then fail "docker/Dockerfile: COPY source $s is excluded by .dockerignore"; fi
    done
    echo "checked COPY sources:" $sources
    ;;
  base-image)
    default="$(awk -F= '/^ARG BASE_IMAGE=/ { print $2; exit }' docker/Dockerfile)"
    [ "$default" = debian:bookworm ] || fail "docker/Dockerfile: default BASE_IMAGE = '$default', expected debian:bookworm"
    grep -q -F -e '--build-arg "BASE_IMAGE=$base"' scripts/test-containers \
      || fail "scripts/test-containers does not pass --build-arg BASE_IMAGE=\$base"
    grep -q -x -F 'base=localhost/bookworm-base' scripts/test-containers \
      || fail "scripts/test-containers: its base is not localhost/bookworm-base"
    ;;
  compose)
    command -v docker-compose > /dev/null || { echo "docker-compose missing (apt-get install docker-compose): compose files not validated"; exit 77; }
    docker-compose -f docker/compose.yaml config -q || fail "docker/compose.yaml does not validate"
    docker-compose -f docker/compose.yaml -f docker/compose.discovery.yaml config -q || fail "docker/compose.discovery.yaml does not validate"
    services="$(docker-compose -f docker/compose.yaml config --services | sort | tr '\n' ' ')"
    [ "$services" = "twin uav0 uav1 uav2 uav3 uav4 " ] || fail "docker/compose.yaml services = $services: expected twin uav0..uav4"
    services="$(docker-compose -f docker/compose.yaml -f docker/compose.discovery.yaml config --services | sort | tr '\n' ' ')"
    [ "$services" = "discovery twin uav0 uav1 uav2 uav3 uav4 " ] || fail "the discovery variant's services = $services: expected discovery twin uav0..uav4"
    merged="$(docker-compose -f docker/compose.yaml -f docker/compose.discovery.yaml config)"
    [ "$(grep -c 'ROS_DISCOVERY_SERVER: 172.29.42.2:11811' <<< "$merged")" = 6 ] \
      || fail "the discovery variant: ROS_DISCOVERY_SERVER is not set for the twin and the five agents"
    grep -q -e '- readyz' <<< "$(docker-compose -f docker/compose.yaml config)" || fail "docker/compose.yaml: the twin's health check is not entrypoint readyz"
    # The twin answers the name other containers reach it by (its Host check).
    grep -A1 -e '- --allow-host' <<< "$(docker-compose -f docker/compose.yaml config)" | grep -q -x -e ' *- twin' \
      || fail "docker/compose.yaml: the twin is not given --allow-host twin"
    ISAC_ALLOW_HOST=twin.example docker-compose -f docker/compose.yaml config | grep -q -x -e ' *- twin.example' \
      || fail "docker/compose.yaml: ISAC_ALLOW_HOST does not reach the twin's --allow-host"
    ;;
  entrypoint)
    help="$(docker/entrypoint help)" || fail "docker/entrypoint help exits non-zero"
    for word in twin agent isac readyz livez "fastdds discovery"; do
      grep -q "^  $word" <<< "$help" || fail "docker/entrypoint help does not name $word"
    done
    docker/entrypoint readyz 99999x > /dev/null 2>&1
    [ $? = 2 ] || fail "docker/entrypoint readyz 99999x: expected exit 2 (bad port)"
    err="$(docker/entrypoint readyz x 2>&1)"
    grep -q "PORT = x: expected a port number" <<< "$err" || fail "docker/entrypoint readyz x said: $err"
    # Port 1 on loopback: nothing listens there.
    docker/entrypoint readyz 1 > /dev/null 2>&1
    [ $? = 1 ] || fail "docker/entrypoint readyz 1 (closed port): expected exit 1"
    docker/entrypoint fastdds shm clean > /dev/null 2>&1
    [ $? = 2 ] || fail "docker/entrypoint fastdds shm clean: expected exit 2 (only the discovery verb)"
    [ "$(docker/entrypoint echo passed through)" = "passed through" ] || fail "docker/entrypoint does not pass other commands through"
    ;;
  runtime)
    [ -x "$build_dir/services/twin/isac-twin" ] && [ -f web/dist/index.html ] || { echo "no built programs or web/dist: nothing to stage"; exit 77; }
    [ "$(readlink -f "$build_dir")" = "$(readlink -f build)" ] || { echo "docker/stage-runtime reads build/; this build is $build_dir"; exit 77; }
    stage="$(mktemp -d)"
    trap 'rm -rf "$stage"' EXIT
    docker/stage-runtime "$stage" > "$stage.log" 2>&1 || { cat "$stage.log" >&2; fail "docker/stage-runtime failed"; }
    rm -f "$stage.log"
    root="$stage/opt/isac"
    for f in bin/isac-twin bin/isac-agent bin/isac bin/entrypoint bin/fast-discovery-server config/paper.json \
      models/paper.pt web/index.html share/packages.txt; do
      [ -e "$root/$f" ] || fail "docker/stage-runtime did not stage opt/isac/$f"
    done
    [ -x "$stage/stage-runtime" ] || fail "docker/stage-runtime did not stage itself (for --install)"
    # With only the staged libraries (and libc6's), every program resolves every library there.
    for p in isac-twin isac-agent isac fast-discovery-server; do
      while read -r name path; do
        case "$path" in
          "$stage/lib/$name") ;;
          *) real="$(readlink -f "$path")"
             { dpkg-query -S "$path" "$real" "${real#/usr}" 2> /dev/null || true; } | grep -q '^libc6:' \
               || fail "$p loads $name from $path, not from the staged lib/" ;;
        esac
      done < <(LD_LIBRARY_PATH="$stage/lib" ldd "$root/bin/$p" | awk '$2 == "=>" { print $1, $3 }')
    done
    expected="$("$build_dir/tools/isac/isac" eval --policy greedy --episodes 2 --json)"
    staged="$(cd "$root" && LD_LIBRARY_PATH="$stage/lib" bin/isac eval --policy greedy --episodes 2 --json)"
    [ -n "$expected" ] && [ "$staged" = "$expected" ] || fail "the staged isac eval printed other bytes than the build's"
    for p in libtorch1.13 libfastrtps2.9 libcpp-httplib0.11 libsqlite3-0 fastdds-tools; do
      grep -q "^$p " "$root/share/packages.txt" || fail "share/packages.txt lacks $p"
    done
    while read -r p version; do
      [ -s "$root/share/copyright/$p" ] || fail "no copyright file staged for $p"
    done < "$root/share/packages.txt"
    echo "$(ls "$stage/lib" | wc -l) libraries, $(du -sm "$stage/lib" | cut -f1) MB, from $(wc -l < "$root/share/packages.txt") packages"
    ;;
  *) echo "check_container_files.sh: CHECK = $check: expected copy-sources, base-image, compose, entrypoint or runtime" >&2; exit 2 ;;
esac
[ "$failures" = 0 ]
