"""The lab's page: the controls (built by ``lab.js`` from the server's control table), the report's
image viewer (``comparison.site.viewer_block.viewer_section``, the same block as on a report's
scene page) showing the raster, the Mitsuba image and the error, the measures, the chart and the
topic presets."""

from __future__ import annotations

from comparison.site.viewer_block import viewer_section

__all__ = ["lab_page"]

_IMAGES = [
    {"name": "raster", "label": "raster (NumPy)", "values": "values/raster.js"},
    {"name": "reference", "label": "Mitsuba", "values": "values/reference.js"},
    {"name": "error", "label": "error (per pixel)", "values": "values/error.js"},
]


def lab_page() -> str:
    """The HTML of ``/lab/`` (static: everything live arrives over the WebSocket)."""
    viewer = viewer_section(_IMAGES, 0.0, css_width=560).replace(
        '<h2 id="viewer">Image viewer</h2>', '<h2 id="viewer">Raster | Mitsuba | error</h2>'
    )
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>localillum lab</title>"
        "<link rel='stylesheet' href='/style.css'><link rel='stylesheet' href='lab.css'></head>"
        "<body><h1>localillum lab <span class='note'>the lecture's local models on sliders, "
        "against a converging Mitsuba render</span></h1>"
        "<div id='error' class='failed' data-count='0' hidden></div>"
        "<div class='lab'><form id='controls' class='panel' onsubmit='return false'>"
        "<fieldset id='presets'><legend>Topics: predict, then reveal</legend>"
        "<select id='preset'></select> <button type='button' id='apply-preset'>set up</button>"
        "<p id='question' class='note'></p><button type='button' id='reveal' hidden>reveal</button>"
        "<p id='answer' class='note' hidden></p></fieldset></form>"
        "<div class='panel' id='view'>"
        "<p><span id='raster-status' data-seq='0'>raster: waiting</span><br>"
        "<span id='reference-status' data-passes='0'>Mitsuba: starting</span></p>"
        f"{viewer}"
        "<h2>Error</h2><div class='strip'><figure><canvas id='heat' width='280' height='120'></canvas>"
        "<figcaption id='heat-caption'>per-pixel error</figcaption></figure>"
        "<figure><canvas id='chart' width='320' height='180'></canvas>"
        "<figcaption id='chart-caption'>error against the parameter last dragged</figcaption></figure></div>"
        "<table id='measures' data-relmse=''><tr><th class='l'>measure</th><th>value</th>"
        "<th>reference noise</th><th class='l'>verdict</th></tr></table>"
        "<p><button type='button' id='snapshot'>save this state</button> <span id='snapshot-link'></span></p>"
        "<details><summary>scene description and what Mitsuba cannot represent</summary>"
        "<p id='description' class='note'></p><ul id='notes' class='note'></ul></details>"
        "</div></div><script src='lab.js'></script></body></html>"
    )
