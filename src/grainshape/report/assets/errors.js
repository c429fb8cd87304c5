/* grainshape report: record every script error and console error, for the page check below. */
(function () {
  "use strict";
  var errors = [];
  window.grainshapeErrors = errors;
  window.addEventListener("error", function (e) {
    var where = e.filename ? " (" + e.filename.split("/").pop() + ":" + e.lineno + ")" : "";
    errors.push((e.message || ("resource failed to load: " + (e.target && (e.target.src || e.target.href)))) + where);
  }, true);
  /* the page's Content-Security-Policy forbids every external load: any attempt is an error */
  document.addEventListener("securitypolicyviolation", function (e) {
    errors.push("blocked load of " + (e.blockedURI || "?") + " (" + e.violatedDirective + ")");
  });
  window.addEventListener("unhandledrejection", function (e) { errors.push("unhandled rejection: " + e.reason); });
  var original = console.error;
  console.error = function () {
    errors.push(Array.prototype.map.call(arguments, String).join(" "));
    return original.apply(console, arguments);
  };
})();
