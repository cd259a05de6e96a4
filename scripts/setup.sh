#!/usr/bin/env bash
# Idempotent set-up for a fresh Debian/Ubuntu machine: system packages for software
# Vulkan rendering (only where no GPU driver is present) and FFmpeg, then a virtual
# environment at .venv with the pinned package. Safe to run again: each step checks first.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
. /etc/os-release

have_vulkan_icd() {
  # An NVIDIA driver or a Mesa new enough for SAPIEN (>= 23, which has external semaphores).
  ls /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json >/dev/null 2>&1 && return 0
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge 23 && return 0
  return 1
}

need_apt=()
have_vulkan_icd || need_apt+=(vulkan)
dpkg-query -W -f='${Status}' ffmpeg 2>/dev/null | grep -q "ok installed" || need_apt+=(ffmpeg)
# A minimal TeX for the table-compile test (booktabs, multirow, makecell, bm, xcolor), and
# poppler's pdftoppm for each table's PNG.
dpkg-query -W -f='${Status}' texlive-latex-extra 2>/dev/null | grep -q "ok installed" || need_apt+=(tex)
dpkg-query -W -f='${Status}' poppler-utils 2>/dev/null | grep -q "ok installed" || need_apt+=(tex)
if [ ${#need_apt[@]} -gt 0 ] && command -v apt-get >/dev/null; then
  echo "[setup] system packages: ${need_apt[*]} (${PRETTY_NAME})"
  export DEBIAN_FRONTEND=noninteractive
  if [[ " ${need_apt[*]} " == *" vulkan "* && "${ID}" == "debian" && "${VERSION_CODENAME}" == "bookworm" ]]; then
    # Debian 12's own Mesa 22.3 lavapipe lacks VK_KHR_external_semaphore_fd: SAPIEN
    # then finds no rendering device. bookworm-backports carries Mesa 25.
    src=/etc/apt/sources.list.d/bookworm-backports.sources
    if [ ! -f "$src" ]; then
      printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' | $SUDO tee "$src" >/dev/null
    fi
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers libvulkan1 >/dev/null
  else
    $SUDO apt-get update -qq
    [[ " ${need_apt[*]} " == *" vulkan "* ]] && $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
  fi
  [[ " ${need_apt[*]} " == *" ffmpeg "* ]] && $SUDO apt-get install -y -qq ffmpeg >/dev/null
  [[ " ${need_apt[*]} " == *" tex "* ]] && $SUDO apt-get install -y -qq --no-install-recommends \
    texlive-latex-base texlive-latex-recommended texlive-latex-extra poppler-utils >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv with $PY"
  "$PY" -m venv .venv
fi
stamp=.venv/.roboreel-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "[setup] installing roboreel and its pinned dependencies"
  .venv/bin/python -m pip install -q --upgrade "pip>=25"   # pip 23 backtracks for minutes on this set
  .venv/bin/python -m pip install -q "torch==2.13.0"        # the CPU build first (CUDA build is ~3 GB)
  .venv/bin/python -m pip install -q -e ".[dev,lerobot,openpi${ROBOREEL_EXTRAS:+,$ROBOREEL_EXTRAS}]"
  # lerobot 0.3.x declares gymnasium<1 (ManiSkill 3 needs 1.x) and no torch cap: its other
  # requirements are pinned in the `lerobot` extra, the package itself goes in without deps.
  .venv/bin/python -m pip install -q --no-deps "lerobot==0.3.2"
  touch "$stamp"
fi
# A plain `import torchvision` (lerobot-train, a user's script) gets the stubs the project's own
# imports get: a start-up hook in site-packages (roboreel/torchvision_hook.py says why).
.venv/bin/python -m roboreel.torchvision_hook
echo "[setup] ready: $(.venv/bin/python -c 'import roboreel, mani_skill, sapien; print("roboreel", roboreel.__version__, "mani_skill", mani_skill.__version__, "sapien", sapien.__version__)')"
