// The sNNPB course kit: a tap (or click) on an animation's frame opens that frame full size in a
// tab of its own, where a phone can zoom it, as a tap on the book's other figures does (those are
// links to their image files, book/_ext/offline_book.py; the widgets' figures: offline-widgets.js).
// The frames are data: URLs, which a browser will not open as a page: the frame is opened as a
// blob, made here from the URL's bytes, within the tap itself (no pop-up blocker stops it).
(function () {
  function blobOf(dataUrl) {
    var comma = dataUrl.indexOf(",");
    var type = dataUrl.slice(5, comma).split(";")[0] || "image/png";
    var bytes = atob(dataUrl.slice(comma + 1).replace(/\s/g, ""));
    var array = new Uint8Array(bytes.length);
    for (var i = 0; i < bytes.length; i++) {
      array[i] = bytes.charCodeAt(i);
    }
    return new Blob([array], {type: type});
  }
  document.addEventListener("click", function (event) {
    var img = event.target && event.target.closest && event.target.closest('img[id^="_anim_img"]');
    if (!img || !img.src) {
      return;
    }
    var src = img.src.indexOf("data:") === 0 ? URL.createObjectURL(blobOf(img.src)) : img.src;
    window.open(src, "_blank");
  });
})();
