// Loaded between RequireJS and the widget manager on pages with saved widgets (nb_ipywidgets_js in
// _config.yml). Two fixes for drawing saved widgets with no network:
// 1. @jupyter-widgets/html-manager fetches its icon fonts relative to where RequireJS thinks each
//    of its bundled modules lives, by default a path relative to the page (a 404): point every
//    one of them (and the global the bundle also reads) at the vendored copy next to this file.
//    The modules are defined inside embed-amd.js, so RequireJS never fetches these paths.
// 2. Its widgets typeset their descriptions with the MathJax 2 call MathJax.Hub.Queue, which
//    MathJax 3 (the book's) does not have: every widget with a description then throws. A small
//    stand-in forwards that call to MathJax 3's typesetPromise.
// 3. A tap (or click) on a widget's figure opens it full size in a tab of its own, as a tap on
//    the book's other figures does (they are links to their image files).
(function () {
  var dist = new URL("vendor/html-manager-1.0.15/dist/", document.currentScript.src).href;
  window.__jupyter_widgets_assets_path__ = dist;
  if (window.requirejs) {
    var paths = {"@jupyter-widgets/html-manager/dist": dist.replace(/\/$/, "")};
    ["base", "base7", "controls", "controls7", "output", "html-manager"].forEach(function (name) {
      paths["@jupyter-widgets/" + name] = dist + name;  // module uri dist/<name>.js: its folder is dist/
    });
    window.requirejs.config({paths: paths});
  }
  // Registered before the widget manager's own listener, so it runs first; MathJax 3 (a deferred
  // script) has replaced its configuration object by then.
  document.addEventListener("DOMContentLoaded", function () {
    var mj = window.MathJax;
    if (!mj || mj.Hub || !mj.version) {
      return;
    }
    mj.Hub = {
      Queue: function (job) {
        var element = job && job[2];
        if (element && mj.typesetPromise) {
          mj.startup.promise.then(function () { return mj.typesetPromise([element]); });
        }
      }
    };
  });
  document.addEventListener("click", function (event) {
    var img = event.target && event.target.closest && event.target.closest(".jupyter-widgets img");
    if (img && img.src) {
      window.open(img.src, "_blank");
    }
  });
})();
