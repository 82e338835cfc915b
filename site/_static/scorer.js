/* The course's search ranking (conf.py: html_search_scorer).  Sphinx's default puts an API object whose name
   holds the searched word (the module ha3c_teach.toys.fibonacci for "Fibonacci", agent.lap_huber for "LAP") above
   every page, 26 points against a page title's 15: a reader searching a concept should land on the lesson that
   teaches it.  Objects still rank above pages that only mention the word. */
var Scorer = {
  objNameMatch: 6,          // Sphinx: 11
  objPartialMatch: 3,       // Sphinx: 6
  objPrio: {0: 3, 1: 2, 2: -5},   // Sphinx: 15, 5, -5
  objPrioDefault: 0,
  title: 15,
  partialTitle: 7,
  term: 5,
  partialTerm: 2,
};
