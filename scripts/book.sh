#!/usr/bin/env bash
# Build the whole book, executing every notebook, into _build/html, then print the
# report's chapters to _build/html/flexexo-report.pdf (where Chromium is installed).
# Any warning, broken reference or failing notebook fails the build.
source "$(dirname "$0")/_env.sh"
# Sphinx rereads (and so reexecutes) only the pages whose source changed; a change of the
# package changes pages whose source did not. Its saved environment goes, so every page is
# executed against the code as it is now.
rm -rf _build/.doctrees
jupyter-book build . --builder html -W -n --keep-going
python scripts/check_book.py _build/html
python scripts/report_pdf.py _build/html
