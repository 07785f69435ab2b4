// Renders the math that pymdownx.arithmatex marks (\( ... \) inline, \[ ... \] display) with the
// KaTeX shipped in assets/katex: the site needs no network. A formula KaTeX cannot parse is an
// error in the console, which `make docs-check` fails on.
document.addEventListener("DOMContentLoaded", function () {
  document.querySelectorAll(".arithmatex").forEach(function (el) {
    renderMathInElement(el, {
      delimiters: [{left: "\\[", right: "\\]", display: true}, {left: "\\(", right: "\\)", display: false}],
      throwOnError: true,
      errorCallback: function (msg, err) { console.error("KaTeX: " + msg + " " + err); },
    });
  });
});
