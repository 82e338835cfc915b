/* sphinx-book-theme draws its sidebar buttons in the bar above each article, but the theme under it listens only to
   the first such button of the page, in the header this site hides (site.css).  Forward a click on the visible
   buttons to the ones listened to, so that the navigation and the contents open on a narrow screen too. */
document.addEventListener("DOMContentLoaded", function () {
  [".primary-toggle", ".secondary-toggle"].forEach(function (sel) {
    var listened = document.querySelector(sel);
    document.querySelectorAll(".bd-header-article " + sel).forEach(function (button) {
      if (listened && button !== listened) {
        button.addEventListener("click", function (e) { e.preventDefault(); e.stopPropagation(); listened.click(); });
      }
    });
  });
});

/* Search, read as a reader reads it.  Sphinx takes a result's snippet from the page's whole [role=main], which
   this theme fills with its buttons ("System Settings Light Dark") and the page's contents list besides the
   article, and from the TeX source of the formulas.  Keep the article only, and the formulas without their TeX
   delimiters. */
document.addEventListener("DOMContentLoaded", function () {
  // searchtools.js may run after this file: the override waits until every script has run
  if (typeof Search === "undefined") return;
  const sphinxHtmlToText = Search.htmlToText;
  Search.htmlToText = function (htmlString, anchor) {
    const doc = new DOMParser().parseFromString(htmlString, "text/html");
    const main = doc.querySelector('[role="main"]'), article = doc.querySelector("article.bd-article");
    if (main && article) main.replaceChildren(article);
    doc.querySelectorAll(".math").forEach(function (el) {
      el.textContent = el.textContent
        .replace(/\\[()\[\]]|\$\$/g, "")                                   // the delimiters
        .replace(/\\(?:big|Big|bigg|Bigg|left|right)\b/g, "")                 // sizes of brackets
        .replace(/\\(?:mathrm|mathcal|mathbf|mathit|mathbb|text|operatorname|boldsymbol)\b/g, "")  // styles
        .replace(/\\[,;:! ]/g, " ")                                          // spaces
        .replace(/\\([A-Za-z]+)/g, "$1")                                     // \sigma -> sigma, \min -> min
        .replace(/[{}]/g, "")                                                 // groups
        .replace(/\s+/g, " ").trim();
    });
    return sphinxHtmlToText(doc.documentElement.outerHTML, anchor);
  };
});

/* Sphinx highlights the searched words on the page a result opens only where searchtools.js is absent; this
   theme loads it on every page.  Highlight them on every page but the search page itself. */
document.addEventListener("DOMContentLoaded", function () {
  if (typeof SphinxHighlight !== "undefined" && !location.pathname.endsWith("/search.html")) {
    SphinxHighlight.highlightSearchWords();
  }
});
