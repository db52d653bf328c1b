#!/usr/bin/env bash
# Installs lscan's build and test dependencies from Debian's archive, only those that are missing.
# Does nothing (and needs no network) when everything is present. Uses sudo when not root.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config make
  libeigen3-dev libopencv-dev libpcl-dev libtbb-dev libflann-dev libceres-dev
  libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev libyaml-cpp-dev
  libopencv-contrib-dev  # calib/charuco_board.cpp: ChArUco boards (OpenCV aruco module)
  libopen3d-dev  # only bench/registration_bench links it: Open3D's ICP side by side with lscan's
  libaravis-dev  # apps/line/genicam_source (GenICam cameras: GigE Vision, USB3 Vision)
  aravis-tools   # arv-fake-gv-camera-0.8, the fake GigE Vision camera tests/cell_io starts
  libsqlite3-dev sqlite3  # lscan run's part log (apps/line/part_log.cpp); the shell: its tests
  libmosquitto-dev mosquitto  # MQTT output (apps/line/mqtt_publisher.cpp); the broker: its tests
  openssl  # tests/line_outputs makes the CA and broker certificates of the MQTT-over-TLS test
  libmodbus-dev  # the Modbus TCP server for the PLC (apps/line/modbus_server.cpp) and its tests
  clang-14 libfuzzer-14-dev libclang-rt-14-dev  # the sanitizer tree: make test-asan, make fuzz
  util-linux  # setpriv: tests/hardening reads a model as an unprivileged user
  libcpp-httplib-dev libjs-three libjs-chart.js  # the line's web page (apps/line/web_server, apps/web)
  chromium nodejs  # tests/web: the page in headless Chromium, driven over DevTools by a Node script
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
