#!/usr/bin/env bash
# Render a report's index.html in headless Chromium to PNG, to look at it as a reader's browser
# shows it (fonts, inline SVG, tables), not only as text.
#
#   scripts/screenshot-report.sh REPORT/index.html [OUT.png] [WIDTH] [PAGE_HEIGHT]
#
# Writes OUT.png (default: beside the HTML), the whole page at WIDTH pixels (default 1280),
# cropped to its content, and, when PAGE_HEIGHT is given, the same cut into pages
# OUT-01.png, OUT-02.png, ... of that height, to look at a long report part by part.
# Needs Chromium (Debian: apt-get install chromium; installed here when missing and run as
# root) and, for cropping and pages, Python's Pillow (pip install pillow).
set -euo pipefail

html=${1:?usage: $0 REPORT/index.html [OUT.png] [WIDTH] [PAGE_HEIGHT]}
out=${2:-${html%.html}.png}
width=${3:-1280}
page_height=${4:-}
[ -f "$html" ] || { echo "$0: $html: no such file" >&2; exit 2; }
mkdir -p "$(dirname "$out")"

browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    browser=$(command -v chromium)
  else
    echo "$0: needs Chromium: apt-get install chromium" >&2
    exit 2
  fi
fi

profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
# A window taller than any report; the blank below the page is cropped away afterwards. A
# closed network refuses Chromium's background connections: the flags stop it making them.
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --disable-default-apps --hide-scrollbars --user-data-dir="$profile" \
  --window-size="$width,30000" --screenshot="$profile/window.png" \
  "file://$(realpath "$html")" 2> "$profile/stderr" || { cat "$profile/stderr" >&2; exit 1; }
[ -s "$profile/window.png" ] || { cat "$profile/stderr" >&2; echo "$0: no screenshot written" >&2; exit 1; }

if ! python3 -c 'import PIL' 2>/dev/null; then
  echo "$0: Pillow missing (pip install pillow): writing the whole window uncropped" >&2
  cp "$profile/window.png" "$out"
  echo "$out"
  exit 0
fi
python3 - "$profile/window.png" "$out" "$page_height" <<'PY'
import sys
from PIL import Image, ImageChops
window, out, page_height = sys.argv[1], sys.argv[2], sys.argv[3]
im = Image.open(window).convert("RGB")
box = ImageChops.difference(im, Image.new("RGB", im.size, (255, 255, 255))).getbbox()
bottom = min(im.height, (box[3] if box else im.height) + 40)
page = im.crop((0, 0, im.width, bottom))
page.save(out)
print(out)
if page_height:
    h = int(page_height)
    stem = out[:-4] if out.endswith(".png") else out
    for k, top in enumerate(range(0, bottom, h), start=1):
        name = f"{stem}-{k:02d}.png"
        page.crop((0, top, im.width, min(bottom, top + h))).save(name)
        print(name)
PY
