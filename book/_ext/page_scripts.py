"""Two fixes to the scripts every page of the book carries, and the book's stylesheet.

* sphinx-thebe adds its inline configuration script twice, so each page
  declares ``const THEBE_JS_URL`` twice and logs a SyntaxError; this drops
  repeated scripts (same file, same body) from each page.
* pydata-sphinx-theme reads ``default_mode`` from the page context and logs
  an error when it is empty; this sets it to "auto" (follow the reader's
  system) unless the configuration gives one.
* ``book/_static/flexexo.css`` is added to every page (wide tables scroll
  inside the page's column).
"""
from pathlib import Path

_STATIC = Path(__file__).resolve().parent.parent / "_static"


def _page_context(app, pagename, templatename, context, doctree):
    seen, kept = set(), []
    for script in context.get("script_files", []):
        # Sphinx registers an inline script with filename None and again with "": one key
        key = (getattr(script, "filename", script) or "", getattr(script, "attributes", {}).get("body"))
        if key not in seen:
            seen.add(key)
            kept.append(script)
    if "script_files" in context:
        context["script_files"][:] = kept
    if not context.get("default_mode"):
        context["default_mode"] = "auto"


def _add_static(app):
    app.config.html_static_path.append(str(_STATIC))


def setup(app):
    app.connect("html-page-context", _page_context, priority=900)
    app.connect("builder-inited", _add_static)
    app.add_css_file("flexexo.css")
    return {"parallel_read_safe": True, "parallel_write_safe": True}
