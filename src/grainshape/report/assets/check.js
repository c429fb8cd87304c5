/* grainshape report: once loaded, check every figure and the viewer and write the result into
 * #report-status (read by the browser test, useful to anyone opening the file). */
(function () {
  "use strict";
  function check() {
    var status = document.getElementById("report-status");
    var images = Array.prototype.slice.call(document.images);
    var broken = images.filter(function (img) { return !(img.complete && img.naturalWidth > 0); });
    var viewer = window.grainshapeViewer, viewerText = "no viewer", lit = 0, renderer = "none";
    if (document.getElementById("grainshape-viewer")) {
      if (viewer && viewer.ready) {
        try { lit = viewer.litPixels(); } catch (e) { window.grainshapeErrors.push("litPixels: " + e); }
        renderer = viewer.renderer;
        viewerText = lit > 0 ? "viewer ready (" + renderer + ", " + viewer.grains + " grains, " + lit + " lit pixels)"
                             : "viewer blank (" + renderer + ")";
      } else {
        viewerText = "viewer failed";
      }
    }
    var interaction = "";
    if (viewer && viewer.ready && /selftest/.test(window.location.search + window.location.hash)) {
      try { interaction = selfTest(viewer); } catch (e) { window.grainshapeErrors.push("self-test: " + e); }
      status.setAttribute("data-interaction", interaction);
      interaction = ", interaction: " + interaction;
    }
    var errors = window.grainshapeErrors || [];
    var ok = broken.length === 0 && errors.length === 0 &&
             (viewerText === "no viewer" || lit > 0);
    status.setAttribute("data-images", String(images.length));
    status.setAttribute("data-broken", String(broken.length));
    status.setAttribute("data-renderer", renderer);
    status.setAttribute("data-lit", String(lit));
    status.setAttribute("data-errors", String(errors.length));
    status.setAttribute("data-ok", ok ? "true" : "false");
    status.textContent = (ok ? "ok: " : "problem: ") + images.length + " images" +
      (broken.length ? " (" + broken.length + " broken)" : "") + ", " + viewerText +
      interaction + (errors.length ? ", errors: " + errors.join(" | ") : "");
  }

  /* Drive the viewer like a user (drag, wheel, selector) and report which actions changed the
   * picture; the viewer is left as it was found apart from the selected grain. */
  function selfTest(viewer) {
    var c = viewer.canvas, r = c.getBoundingClientRect(), x = r.left + r.width / 2, y = r.top + r.height / 2;
    function pointer(type, dx, dy) {
      c.dispatchEvent(new PointerEvent(type, {clientX: x + dx, clientY: y + dy, pointerId: 7,
                                              bubbles: true, cancelable: true}));
    }
    var results = [], h0 = viewer.snapshot();
    pointer("pointerdown", 0, 0); pointer("pointermove", 40, 25); pointer("pointerup", 40, 25);
    var h1 = viewer.snapshot();
    results.push("drag " + (h1 !== h0 ? "ok" : "unchanged"));
    c.dispatchEvent(new WheelEvent("wheel", {deltaY: -300, bubbles: true, cancelable: true}));
    var h2 = viewer.snapshot();
    results.push("wheel " + (h2 !== h1 ? "ok" : "unchanged"));
    if (viewer.grains > 1) {
      viewer.select(viewer.grains - 1);
      results.push("select " + (viewer.snapshot() !== h2 ? "ok" : "unchanged"));
    }
    return results.join(" ");
  }
  if (document.readyState === "complete") { check(); } else { window.addEventListener("load", check); }
})();
