// fleetkb console: the operator's page over the hub's ordinary API.
// No framework, no build step: views are functions that fill #view from
// API answers; the token lives in this tab's sessionStorage only.
"use strict";

const KB = "https://w3id.org/fleetkb#";
const RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
const RDFS_LABEL = "http://www.w3.org/2000/01/rdf-schema#label";
const PREFIXES = {
  kb: KB,
  rdf: "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
  rdfs: "http://www.w3.org/2000/01/rdf-schema#",
  owl: "http://www.w3.org/2002/07/owl#",
  xsd: "http://www.w3.org/2001/XMLSchema#",
  prov: "http://www.w3.org/ns/prov#",
};
const KINDS = ["actions", "objects", "plans", "experiences", "ontology"];

const S = { token: null, fleet: null, summary: null, labels: new Map(), itemLabels: new Map(), events: [], stream: null, view: null };

// ---------- small DOM helpers ----------
function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat(Infinity)) if (c !== null && c !== undefined && c !== false) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}
const SVGNS = "http://www.w3.org/2000/svg";
function svg(tag, attrs, ...children) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children.flat(Infinity)) if (c) e.append(c);
  return e;
}
const view = () => document.getElementById("view");
function show(...nodes) { view().replaceChildren(...nodes.flat(Infinity).filter((n) => n !== null && n !== undefined && n !== false)); }
function toast(text) {
  const t = el("div", { text });
  document.getElementById("toast").append(t);
  setTimeout(() => t.remove(), 5000);
}
function when(iso) { return iso ? iso.replace("T", " ").replace(/(\.\d+)?Z$/, " UTC") : "never"; }
function short(id) { return id ? id.slice(0, 8) : ""; }

// ---------- API ----------
class ApiError extends Error {
  constructor(status, body) {
    const message = body && body.message ? body.message : "HTTP " + status;
    super(message);
    this.status = status;
    this.code = body && body.error;
    this.details = (body && body.details) || [];
  }
}
async function api(path, init) {
  init = Object.assign({}, init);
  init.headers = Object.assign({ Authorization: "Bearer " + S.token }, init.headers);
  const r = await fetch(path.startsWith("/fleets") ? path : "/fleets/" + encodeURIComponent(S.fleet) + path, init);
  if (!r.ok) {
    let body = null;
    try { body = await r.json(); } catch (_) { /* not JSON */ }
    throw new ApiError(r.status, body);
  }
  return r;
}
const getJson = async (path) => (await api(path, { headers: { Accept: "application/json" } })).json();
async function getNt(kind, id, commit) {
  try {
    const q = commit ? "?commit=" + commit : "";
    return await (await api("/items/" + kind + "/" + encodeURIComponent(id) + q, { headers: { Accept: "application/n-triples" } })).text();
  } catch (e) {
    if (e.status === 404) return "";
    throw e;
  }
}
async function sparql(query) {
  const r = await api("/sparql", {
    method: "POST",
    headers: { "Content-Type": "application/x-www-form-urlencoded", Accept: "application/sparql-results+json, text/turtle;q=0.5" },
    body: new URLSearchParams({ query }),
  });
  const text = await r.text();
  try { return JSON.parse(text); } catch (_) { return { text }; }
}
function prefixes() { return Object.entries(PREFIXES).map(([p, i]) => "PREFIX " + p + ": <" + i + ">\n").join(""); }

// A parser's list of every token it would have taken is long; a person needs its start.
function shorten(text) { return text.replace(/(expected one of .{0,70},)[^]{40,}$/, "$1 \u2026"); }
function errorBox(e, where) {
  const box = el("div", { class: "errors", role: "alert" }, el("strong", { text: (where ? where + ": " : "") + shorten(e.message) }));
  const items = [];
  for (const d of e.details || []) {
    if (d.line) items.push("at line " + d.line + (d.column ? ", column " + d.column : "") + (d.message && !e.message.includes(d.message) ? ": " + shorten(d.message) : ""));
    else if (d.message) items.push((d.item ? d.item + ": " : "") + plainIris(d.message) + (d.component ? " (" + d.component + ")" : ""));
    else items.push(JSON.stringify(d));
  }
  if (items.length) box.append(el("ul", {}, items.map((t) => el("li", { text: t }))));
  return box;
}

// A parse error's line, selected in the text area that holds the input.
function selectErrorLine(area, e) {
  const d = (e.details || []).find((x) => x.line);
  if (!d) return;
  const lines = area.value.split("\n");
  const start = lines.slice(0, d.line - 1).reduce((n, l) => n + l.length + 1, 0);
  area.focus();
  area.setSelectionRange(start, start + (lines[d.line - 1] || "").length);
}

// ---------- RDF: N-Triples terms and labels ----------
const TERM = /<([^>]*)>|(_:[A-Za-z0-9_.\-]+)|"((?:[^"\\]|\\.)*)"(?:@([A-Za-z0-9-]+)|\^\^<([^>]*)>)?/g;
function unescapeLit(s) { return s.replace(/\\u([0-9A-Fa-f]{4})|\\U([0-9A-Fa-f]{8})|\\(.)/g, (m, u, U, c) => u || U ? String.fromCodePoint(parseInt(u || U, 16)) : ({ n: "\n", t: "\t", r: "\r" }[c] || c)); }
function parseNt(text) {
  const out = [];
  for (const line of (text || "").split("\n")) {
    const l = line.trim();
    if (!l || l.startsWith("#")) continue;
    const terms = [];
    TERM.lastIndex = 0;
    let m;
    while (terms.length < 3 && (m = TERM.exec(l))) {
      if (m[1] !== undefined) terms.push({ t: "iri", v: m[1] });
      else if (m[2] !== undefined) terms.push({ t: "bnode", v: m[2] });
      else terms.push({ t: "lit", v: unescapeLit(m[3]), lang: m[4], dt: m[5] });
    }
    if (terms.length === 3) out.push({ s: terms[0], p: terms[1], o: terms[2], key: l });
  }
  return out;
}
function localName(iri) {
  const m = /[#/]([^#/]+)\/?$/.exec(iri || "");
  return m ? decodeURIComponent(m[1]) : iri;
}
function label(iri) { return S.labels.get(iri) || localName(iri); }
function termNode(t) {
  if (t.t === "iri") return el("span", { title: t.v }, label(t.v));
  if (t.t === "bnode") return el("span", { class: "muted", title: t.v }, "(node)");
  const lit = "\u201c" + t.v + "\u201d" + (t.lang ? "@" + t.lang : "");
  return el("span", { title: t.dt || "" }, lit);
}
function tripleNode(tr) { return el("span", {}, termNode(tr.s), " \u2014 ", el("em", {}, termNode(tr.p)), " \u2014 ", termNode(tr.o)); }
function sparqlTerm(b) {
  if (!b) return el("span", { class: "muted" }, "");
  if (b.type === "uri") return termNode({ t: "iri", v: b.value });
  if (b.type === "bnode") return termNode({ t: "bnode", v: b.value });
  return termNode({ t: "lit", v: b.value, lang: b["xml:lang"], dt: b.datatype });
}

async function loadLabels() {
  const q = prefixes() + `SELECT ?s ?l ?g WHERE {
  { ?s rdfs:label ?l } UNION { ?s kb:name ?l } UNION { GRAPH ?g { ?s rdfs:label ?l } }
  FILTER(lang(?l) = "" || langMatches(lang(?l), "en"))
}`;
  try {
    const r = await sparql(q);
    for (const b of (r.results && r.results.bindings) || []) {
      if (!S.labels.has(b.s.value) || !(b.l["xml:lang"] || "")) S.labels.set(b.s.value, b.l.value);
      if (b.g && !S.itemLabels.has(b.g.value)) S.itemLabels.set(b.g.value, b.l.value);
    }
  } catch (e) { toast("labels could not be loaded: " + e.message); }
}
function itemGraph(kind, id) { return S.summary.graph_base + kind + "/" + id; }
function itemLink(key) {
  const [kind, id] = key.split("/");
  const l = S.itemLabels.get(itemGraph(kind, id));
  return el("a", { href: "#/item/" + kind + "/" + encodeURIComponent(id) }, key, l ? el("span", { class: "muted" }, " (" + l + ")") : null);
}
// The hub's messages name terms as <IRI> or kb:name; a person reads labels.
function plainIris(text) {
  return text.replace(/<([^>\s]+)>/g, (m, i) => "\u201c" + label(i) + "\u201d")
    .replace(/(\^\^)?\b(kb|prov|rdfs|rdf|owl|xsd):([A-Za-z][\w-]*)/g, (m, dt, p, n) => dt ? m : "\u201c" + label(PREFIXES[p] + n) + "\u201d");
}
// Conflict reasons in plain words: the hub's message with IRIs replaced by labels.
function plainReason(r) {
  const words = { functional_property: "Two values where only one is allowed", single_valued: "Two values where only one is allowed", delete_vs_change: "One side deleted it while the other changed it", invalid: "The merged item breaks its shapes" };
  const msg = plainIris(r.message || "");
  return el("li", {}, el("strong", {}, (words[r.code] || r.code) + ": "), msg);
}

// ---------- sign in, routing, events ----------
async function signIn(token) {
  S.token = token;
  const fleets = await getJson("/fleets");
  if (!fleets.length) throw new Error("this token belongs to no fleet");
  S.fleet = fleets[0].name;
  S.summary = await getJson("/fleets/" + encodeURIComponent(S.fleet));
  sessionStorage.setItem("fleetkb-token", token);
  document.getElementById("fleet-name").textContent = S.fleet + " \u00b7 " + S.summary.you.id + " (" + S.summary.you.role + ")";
  document.getElementById("sign-in").hidden = true;
  document.getElementById("nav").hidden = false;
  setConflictCount(S.summary.open_conflicts);
  await loadLabels();
  listen();
}
function signOut() {
  sessionStorage.removeItem("fleetkb-token");
  if (S.stream) S.stream.abort();
  location.hash = "";
  location.reload();
}
function setConflictCount(n) { document.getElementById("conflict-count").textContent = n ? String(n) : ""; }
async function refreshSummary() {
  S.summary = await getJson("/fleets/" + encodeURIComponent(S.fleet));
  setConflictCount(S.summary.open_conflicts);
}

// /events as a fetch stream (EventSource cannot send the token).
async function listen() {
  const ctl = new AbortController();
  S.stream = ctl;
  const dot = document.getElementById("live-dot");
  try {
    const r = await api("/events", { headers: { Accept: "text/event-stream" }, signal: ctl.signal });
    dot.classList.add("on");
    const reader = r.body.getReader();
    const dec = new TextDecoder();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += dec.decode(value, { stream: true });
      let at;
      while ((at = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, at);
        buf = buf.slice(at + 2);
        let name = "message";
        const data = [];
        for (const line of block.split("\n")) {
          if (line.startsWith("event:")) name = line.slice(6).trim();
          else if (line.startsWith("data:")) data.push(line.slice(5).trimStart());
        }
        if (data.length) {
          try { onEvent(name, JSON.parse(data.join("\n"))); } catch (_) { /* not JSON */ }
        }
      }
    }
  } catch (e) {
    if (ctl.signal.aborted) return;
  } finally { dot.classList.remove("on"); }
  if (!ctl.signal.aborted) setTimeout(listen, 3000);
}
function onEvent(name, data) {
  data.received = new Date().toISOString();
  data.event = name;
  S.events.unshift(data);
  S.events.length = Math.min(S.events.length, 200);
  if (name === "conflict" || name === "resolved" || name === "commit") refreshSummary().catch(() => {});
  if (name === "resolved") toast("Conflict " + data.id + " resolved by " + data.by + " (" + data.take + ")");
  if (name === "conflict") toast("New conflict " + data.id + " on " + data.kind + "/" + data.item);
  const v = S.view;
  if (!v) return;
  if (v.name === "conflict" && name === "resolved" && data.id === v.id) route();
  else if (v.name === "conflicts" && (name === "resolved" || name === "conflict")) route();
  else if (v.name === "activity") route();
  else if (v.name === "overview" && name !== "resolved") route();
}

const ROUTES = {
  overview: viewOverview, items: viewItems, item: viewItem, conflicts: viewConflicts, conflict: viewConflict,
  history: viewHistory, plans: viewPlans, scene: viewScene, experiences: viewExperiences, sparql: viewSparql, activity: viewActivity,
};
async function route() {
  if (!S.token) return;
  const hash = location.hash.replace(/^#\/?/, "") || "overview";
  const [path, query] = hash.split("?");
  const parts = path.split("/").map(decodeURIComponent);
  const name = ROUTES[parts[0]] ? parts[0] : "overview";
  for (const a of document.querySelectorAll("nav a")) {
    const target = a.getAttribute("href").slice(2);
    if (target === name || (name === "conflict" && target === "conflicts") || (name === "item" && target === "items")) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
  const params = new URLSearchParams(query || "");
  S.view = { name, id: parts[1], parts, params };
  try {
    await ROUTES[name](parts.slice(1), params);
  } catch (e) {
    show(errorBox(e, "Could not load this view"));
  }
}

// ---------- overview ----------
async function viewOverview() {
  await refreshSummary();
  const s = S.summary;
  const robots = await getJson("/robots");
  const cards = el("div", { class: "cards" },
    el("div", { class: "card" }, el("b", { text: String(s.open_conflicts) }), el("a", { href: "#/conflicts" }, "open conflicts")),
    KINDS.map((k) => el("div", { class: "card" }, el("b", { text: String(s.counts[k] || 0) }), el("a", { href: "#/items?kind=" + k }, k))));
  const table = el("table", { "aria-label": "Robots" },
    el("thead", {}, el("tr", {}, ["Robot", "Platform", "Last push", "Last sync", "Behind main", "Live"].map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, robots.map((r) => el("tr", {},
      el("td", {}, el("a", { href: "#/history?author=" + encodeURIComponent(r.id) }, r.id)),
      el("td", { text: r.platform || "\u2014" }),
      el("td", {}, r.last_push ? [when(r.last_push_time), " ", el("code", { title: r.last_push }, short(r.last_push))] : el("span", { class: "muted" }, "never pushed")),
      el("td", {}, r.last_sync ? [when(r.last_sync_time), " ", el("code", { title: r.last_sync }, short(r.last_sync))] : el("span", { class: "muted" }, "never synced")),
      el("td", { class: "num", text: r.behind === null ? "\u2014" : r.behind === 0 ? "up to date" : r.behind + " commit" + (r.behind === 1 ? "" : "s") }),
      el("td", {}, r.live_for !== null ? [el("span", { class: "tag live" }, "live"), " ", el("a", { href: "#/scene?robot=" + encodeURIComponent(r.id) }, "scene"), el("span", { class: "muted" }, " expires in " + r.live_for + " s")] : el("span", { class: "muted" }, "not live"))))));
  const others = s.members.filter((m) => m.role !== "robot");
  show(el("h2", { text: "Fleet " + s.name }), el("p", { class: "muted" }, s.description ? s.description.replace(/\.?$/, ". ") : "", "Main is at ", el("code", { title: s.head || "" }, short(s.head) || "nothing yet"), "."),
    cards, el("h3", { text: "Robots" }), robots.length ? table : el("p", { class: "muted", text: "No robots in this fleet." }),
    el("h3", { text: "Other members" }), el("p", {}, others.map((m) => el("span", { class: "tag" }, m.id + " (" + m.role + ")"))));
}

// ---------- items ----------
async function viewItems(_, params) {
  const list = await getJson("/items");
  const kind = params.get("kind") || "";
  const search = el("input", { type: "search", id: "item-search", value: params.get("q") || "", placeholder: "id or label" });
  const select = el("select", { id: "item-kind" }, el("option", { value: "" }, "all kinds"), KINDS.map((k) => el("option", { value: k, selected: k === kind }, k)));
  const body = el("div");
  function render() {
    const q = search.value.trim().toLowerCase();
    const k = select.value;
    const rows = list.filter((i) => (!k || i.kind === k) && (!q || i.id.toLowerCase().includes(q) || (S.itemLabels.get(i.graph) || "").toLowerCase().includes(q)));
    const groups = KINDS.filter((kk) => rows.some((i) => i.kind === kk));
    body.replaceChildren(el("p", { class: "muted", text: rows.length + " of " + list.length + " items" }),
      ...groups.flatMap((kk) => [el("h3", { text: kk }), el("ul", {}, rows.filter((i) => i.kind === kk).map((i) => el("li", {}, itemLink(i.kind + "/" + i.id))))]));
  }
  search.addEventListener("input", render);
  select.addEventListener("change", render);
  render();
  show(el("h2", { text: "Items" }), el("div", { class: "toolbar" }, el("label", { for: "item-search" }, "Search "), search, el("label", { for: "item-kind" }, "Kind "), select), body);
}

async function mainLog(limit) { return getJson("/log?limit=" + (limit || 1000)); }

async function viewItem(parts) {
  const [kind, id] = parts;
  const key = kind + "/" + id;
  let turtle;
  try {
    turtle = await (await api("/items/" + kind + "/" + encodeURIComponent(id), { headers: { Accept: "text/turtle" } })).text();
  } catch (e) {
    if (e.status !== 404) throw e;
    turtle = "# not on main: deleted (its versions are below)";
  }
  const log = await mainLog(1000);
  const versions = log.filter((c) => (c.items || []).includes(key)).reverse(); // oldest first
  const head = el("div");
  show(el("h2", {}, key, " ", el("span", { class: "muted", text: S.itemLabels.get(itemGraph(kind, id)) || "" })),
    el("h3", { text: "Turtle" }), el("pre", { "aria-label": "Turtle of " + key, tabindex: "0" }, turtle), head);
  head.append(el("h3", { text: "Versions and who changed what" }), el("p", { class: "muted busy", text: "Reading " + versions.length + " versions" }));
  const texts = [];
  for (const v of versions.slice(-30)) texts.push({ v, triples: parseNt(await getNt(kind, id, v.id)) });
  // Blame: each current triple is credited to the version that began its unbroken run.
  const blame = new Map();
  for (let i = 0; i < texts.length; i++) {
    const now = new Set(texts[i].triples.map((t) => t.key));
    for (const k of [...blame.keys()]) if (!now.has(k)) blame.delete(k);
    for (const k of now) if (!blame.has(k)) blame.set(k, texts[i].v);
  }
  const current = texts.length ? texts[texts.length - 1].triples : parseNt(await getNt(kind, id));
  const blameTable = el("table", { "aria-label": "Who wrote each triple" },
    el("thead", {}, el("tr", {}, el("th", { scope: "col", text: "Triple" }), el("th", { scope: "col", text: "Written by" }), el("th", { scope: "col", text: "When" }))),
    el("tbody", {}, current.map((t) => { const v = blame.get(t.key); return el("tr", {}, el("td", {}, tripleNode(t)), el("td", { text: v ? v.author : "?" }), el("td", { text: v ? when(v.time) : "" })); })));
  const vlist = el("ol", { reversed: true }, texts.slice().reverse().map((x, ri) => {
    const i = texts.length - 1 - ri;
    const prev = i > 0 ? new Set(texts[i - 1].triples.map((t) => t.key)) : new Set();
    const now = new Set(x.triples.map((t) => t.key));
    const added = x.triples.filter((t) => !prev.has(t.key));
    const removed = i > 0 ? texts[i - 1].triples.filter((t) => !now.has(t.key)) : [];
    return el("li", {}, el("strong", { text: x.v.author }), " ", when(x.v.time), " ", el("code", { title: x.v.id }, short(x.v.id)), " \u2014 ", x.v.message.split("\n")[0],
      x.triples.length === 0 ? el("span", { class: "tag conflict" }, "deleted") : null,
      el("ul", {}, added.map((t) => el("li", { class: "diff-add" }, el("span", { class: "mark", "aria-label": "added" }, "+"), tripleNode(t))),
        removed.map((t) => el("li", { class: "diff-del" }, el("span", { class: "mark", "aria-label": "removed" }, "\u2212"), tripleNode(t)))));
  }));
  head.replaceChildren(el("h3", { text: "Who wrote each triple" }), blameTable, el("h3", { text: "Versions (newest first)" }), versions.length ? vlist : el("p", { class: "muted", text: "No version in main's last 1,000 commits." }));
}

// ---------- conflicts ----------
async function viewConflicts() {
  const list = await getJson("/conflicts?state=all");
  list.sort((a, b) => (a.state === b.state ? (a.created < b.created ? 1 : -1) : a.state === "open" ? -1 : 1));
  const open = list.filter((c) => c.state === "open").length;
  show(el("h2", { text: "Conflicts" }), el("p", { class: "muted", text: open + " open, " + (list.length - open) + " resolved. Open ones first." }),
    el("table", { "aria-label": "Conflicts" },
      el("thead", {}, el("tr", {}, ["Conflict", "State", "Item", "Robot", "Why", "Opened"].map((h) => el("th", { scope: "col", text: h })))),
      el("tbody", {}, list.map((c) => el("tr", {},
        el("td", {}, el("a", { href: "#/conflict/" + c.id }, "Conflict " + c.id)),
        el("td", {}, el("span", { class: "tag " + c.state }, c.state)),
        el("td", {}, itemLink(c.kind + "/" + c.item)),
        el("td", { text: c.robot }),
        el("td", {}, el("ul", { class: "reasons" }, c.reasons.map(plainReason))),
        el("td", { text: when(c.created) }))))));
}

function sideColumn(title, who, triples, others, base, isBase) {
  const otherSets = others.map((o) => new Set(o.map((t) => t.key)));
  const baseSet = new Set(base.map((t) => t.key));
  const items = triples.slice().sort((a, b) => (a.key < b.key ? -1 : 1)).map((t) => {
    const inAll = otherSets.every((s) => s.has(t.key));
    let cls = null;
    let mark = "";
    if (!inAll) {
      if (isBase) { cls = "removed"; mark = "\u2212"; }
      else if (!baseSet.has(t.key)) { cls = "added"; mark = "+"; }
      else { cls = "differs"; mark = "~"; }
    }
    return el("li", { class: cls || "same", title: cls ? (cls === "added" ? "not in base" : cls === "removed" ? "missing from a side" : "not on every side") : null },
      mark ? el("span", { class: "mark", "aria-label": cls }, mark) : null, tripleNode(t));
  });
  return el("section", { class: "side", "aria-label": title },
    el("h3", {}, title, who ? el("span", { class: "muted" }, " \u2014 " + who) : null),
    items.length ? el("ul", {}, items) : el("div", { class: "empty", text: isBase ? "absent (the item did not exist)" : "deleted" }));
}

async function viewConflict(parts) {
  const id = parts[0];
  const c = await getJson("/conflicts/" + encodeURIComponent(id));
  const key = c.kind + "/" + c.item;
  const base = parseNt(c.base), ours = parseNt(c.ours), theirs = parseNt(c.theirs);
  const operator = S.summary.you.role === "operator";
  const status = el("div", { id: "resolve-status", role: "status" });
  const nodes = [el("h2", {}, "Conflict " + c.id + " on ", itemLink(key), " ", el("span", { class: "tag " + c.state }, c.state)),
    el("p", { class: "muted" }, "Opened " + when(c.created) + " when robot " + c.robot + " pushed."),
    el("h3", { text: "Why" }), el("ul", { class: "reasons" }, c.reasons.map(plainReason))];
  if (c.state === "resolved" && c.resolution) {
    nodes.push(el("div", { class: "banner", role: "status", id: "resolved-banner" }, "Resolved by ", el("strong", { text: c.resolution.by }), " at " + when(c.resolution.time) + ", taking " + c.resolution.take,
      c.resolved_in ? [" in commit ", el("code", { title: c.resolved_in }, short(c.resolved_in))] : null, c.resolution.message ? " \u2014 " + c.resolution.message : ""));
  }
  nodes.push(el("p", { class: "legend" }, "Highlighted triples are not on every side: ",
    el("span", { class: "diff-add" }, "+ added since base"), " ", el("span", { class: "diff-del" }, "\u2212 gone from a side"), " ", el("span", { class: "diff-chg" }, "~ kept by one side only")));
  const many = Math.max(base.length, ours.length, theirs.length) > 10;
  const three = el("div", { class: "three" + (many ? " only-diff" : "") });
  nodes.push(el("p", {}, el("label", {}, el("input", { type: "checkbox", id: "only-diff", checked: many, onchange: (e) => three.classList.toggle("only-diff", e.target.checked) }), " Show only the triples that differ")));
  three.append(
    sideColumn("Base (common ancestor)", null, base, [ours, theirs], base, true),
    sideColumn("Ours (main)", c.ours_by ? "written by " + c.ours_by : null, ours, [base, theirs], base, false),
    sideColumn("Theirs (robot " + c.robot + ")", c.theirs_by ? "written by " + c.theirs_by : null, theirs, [base, ours], base, false));
  nodes.push(three);
  if (c.state === "open") {
    if (!operator) nodes.push(el("p", { class: "banner warn", text: "Only an operator may resolve; your token is a " + S.summary.you.role + "'s." }));
    const message = el("input", { type: "text", id: "resolve-message", placeholder: "why (optional)" });
    const take = (side, text) => el("button", { type: "button", class: "primary", "data-take": side, disabled: !operator, onclick: () => resolve(c, { take: side }, status, message) }, text);
    nodes.push(el("h3", { text: "Resolve" }),
      el("div", { class: "actions" }, take("ours", "Keep main's (ours)"), take("theirs", "Take robot's (theirs)"), take("base", "Go back to base"),
        el("label", { for: "resolve-message" }, "Message "), message));
    // Edit: main's item as Turtle (with its ETag, so a later change of main is not overwritten).
    let etag = null;
    let text = c.theirs;
    if (ours.length) {
      try {
        const r = await api("/items/" + c.kind + "/" + encodeURIComponent(c.item), { headers: { Accept: "text/turtle" } });
        etag = r.headers.get("ETag");
        text = await r.text();
      } catch (_) { text = c.ours; }
    }
    const area = el("textarea", { id: "resolve-turtle", rows: "12", spellcheck: "false", "aria-describedby": "turtle-help" }, text);
    const errors = el("div", { id: "turtle-errors" });
    const submit = el("button", { type: "button", id: "resolve-edit", disabled: !operator, onclick: () => resolve(c, Object.assign({ turtle: area.value }, etag ? { if_match: etag } : {}), status, message, area, errors) }, "Resolve with this Turtle");
    nodes.push(el("h3", {}, el("label", { for: "resolve-turtle" }, "Or edit the item (Turtle)")),
      el("p", { id: "turtle-help", class: "muted", text: "Starts from main's version. An empty text deletes the item. The result must pass the item's shapes." }),
      area, errors, el("div", { class: "actions" }, submit));
  }
  nodes.push(status);
  show(...nodes);
}

async function resolve(c, body, status, message, area, errors) {
  if (message && message.value.trim()) body.message = message.value.trim();
  for (const b of document.querySelectorAll(".actions button")) b.disabled = true;
  status.replaceChildren(el("span", { class: "busy", text: "Resolving" }));
  if (errors) errors.replaceChildren();
  if (area) area.removeAttribute("aria-invalid");
  try {
    const r = await api("/conflicts/" + encodeURIComponent(c.id) + "/resolve", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const out = await r.json();
    toast("Resolved: main is now " + short(out.head));
    await route();
  } catch (e) {
    for (const b of document.querySelectorAll(".actions button")) b.disabled = false;
    status.replaceChildren();
    const box = errorBox(e, "The hub refused the resolution");
    if (area && errors) {
      errors.replaceChildren(box);
      area.setAttribute("aria-invalid", "true");
      selectErrorLine(area, e);
    } else status.replaceChildren(box);
  }
}

// ---------- history ----------
async function viewHistory(_, params) {
  const log = (await mainLog(300)).reverse(); // oldest first
  const filter = params.get("author") || "";
  const authors = [...new Set(log.map((c) => c.author))];
  const lane = new Map(authors.map((a, i) => [a, i]));
  const W = Math.max(1200, log.length * 26 + 160), H = authors.length * 30 + 30;
  const detail = el("div", { id: "commit-detail" });
  const pick = (c) => showCommit(c, detail);
  const g = svg("svg", { width: W, height: H, role: "img", "aria-label": "Timeline of main's commits, one lane per author" });
  authors.forEach((a, i) => {
    g.append(svg("line", { x1: 140, x2: W - 10, y1: 25 + i * 30, y2: 25 + i * 30, stroke: "#ddd" }), svg("text", { x: 6, y: 29 + i * 30, text: a }));
  });
  log.forEach((c, i) => {
    const x = 150 + i * 26, y = 25 + lane.get(c.author) * 30;
    const merge = c.parents.length > 1, conflict = (c.conflicts || []).length > 0, resolved = (c.resolved || []).length > 0;
    const fill = conflict ? "#b00020" : resolved ? "#137333" : merge ? "#7b1fa2" : "#0b57d0";
    const title = svg("title", { text: when(c.time) + " " + c.author + ": " + c.message.split("\n")[0] + (merge ? " (merge)" : "") + (conflict ? " (opened conflict " + c.conflicts.join(", ") + ")" : "") });
    const shape = merge ? svg("rect", { class: "node", x: x - 7, y: y - 7, width: 14, height: 14, transform: "rotate(45 " + x + " " + y + ")", fill, tabindex: "0", onclick: () => pick(c), onkeydown: (e) => { if (e.key === "Enter") pick(c); } }, title)
      : svg("circle", { cx: x, cy: y, r: 7, fill, tabindex: "0", onclick: () => pick(c), onkeydown: (e) => { if (e.key === "Enter") pick(c); } }, title);
    g.append(shape);
  });
  const rows = log.slice().reverse().filter((c) => !filter || c.author === filter);
  const table = el("table", { "aria-label": "Commits" },
    el("thead", {}, el("tr", {}, ["When", "Who", "Commit", "What", "Items"].map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, rows.map((c) => el("tr", {},
      el("td", { text: when(c.time) }), el("td", { text: c.author }),
      el("td", {}, el("button", { type: "button", class: "mono", onclick: () => pick(c), "aria-label": "Show commit " + short(c.id) }, short(c.id))),
      el("td", {}, c.message.split("\n")[0], " ", c.parents.length > 1 ? el("span", { class: "tag merge" }, "merge") : null,
        (c.conflicts || []).map((id) => el("a", { class: "tag conflict", href: "#/conflict/" + id }, "conflict " + id)),
        (c.resolved || []).map((id) => el("a", { class: "tag resolved", href: "#/conflict/" + id }, "resolves " + id))),
      el("td", {}, (c.items || []).slice(0, 6).map((k) => el("div", {}, itemLink(k))), (c.items || []).length > 6 ? el("div", { class: "muted", text: "and " + (c.items.length - 6) + " more" }) : null)))));
  show(el("h2", { text: "History of main" }), el("p", { class: "legend" }, "Lanes are authors; ",
    el("span", {}, "\u25cf commit, \u25c6 merge; red opened a conflict, green resolved one. Select a commit to see its changed triples.")),
    filter ? el("p", {}, "Showing commits by " + filter + ". ", el("a", { href: "#/history" }, "Show all")) : null,
    el("div", { class: "timeline" }, g), detail, table);
}
async function showCommit(c, box) {
  box.replaceChildren(el("h3", {}, "Commit ", el("code", { text: short(c.id) }), " by " + c.author + ", " + when(c.time)), el("p", { class: "busy muted", text: "Reading changed items" }));
  const parent = c.parents[0];
  const parts = [el("h3", {}, "Commit ", el("code", { title: c.id, text: short(c.id) }), " by " + c.author + ", " + when(c.time)), el("p", { text: c.message })];
  for (const key of (c.items || []).slice(0, 20)) {
    const [kind, id] = key.split("/");
    const now = parseNt(await getNt(kind, id, c.id));
    const before = parent ? parseNt(await getNt(kind, id, parent)) : [];
    const nowSet = new Set(now.map((t) => t.key)), beforeSet = new Set(before.map((t) => t.key));
    parts.push(el("h3", {}, itemLink(key)), el("ul", {},
      now.filter((t) => !beforeSet.has(t.key)).map((t) => el("li", { class: "diff-add" }, el("span", { class: "mark" }, "+"), tripleNode(t))),
      before.filter((t) => !nowSet.has(t.key)).map((t) => el("li", { class: "diff-del" }, el("span", { class: "mark" }, "\u2212"), tripleNode(t)))));
  }
  box.replaceChildren(...parts);
}

// ---------- pictures: plans ----------
function graphOf(triples) {
  const out = new Map();
  for (const t of triples) {
    const s = t.s.v;
    if (!out.has(s)) out.set(s, new Map());
    const m = out.get(s);
    if (!m.has(t.p.v)) m.set(t.p.v, []);
    m.get(t.p.v).push(t.o);
  }
  return out;
}
const one = (g, s, p) => { const v = g.get(s) && g.get(s).get(p); return v && v.length ? v[0] : null; };
const all = (g, s, p) => (g.get(s) && g.get(s).get(p)) || [];
const ROLE_COLOURS = ["#0b57d0", "#e8710a", "#137333", "#7b1fa2", "#b00020", "#00838f"];
function roleColour(name, i) { return /human|person|operator/i.test(name) ? "#e8710a" : /robot/i.test(name) ? "#0b57d0" : ROLE_COLOURS[(i + 2) % ROLE_COLOURS.length]; }

async function viewPlans(_, params) {
  const plans = await getJson("/items?kind=plans");
  const chosen = params.get("plan") || (plans[0] && plans[0].id);
  const select = el("select", { id: "plan-pick", onchange: (e) => { location.hash = "#/plans?plan=" + encodeURIComponent(e.target.value); } },
    plans.map((p) => el("option", { value: p.id, selected: p.id === chosen }, p.id + (S.itemLabels.get(p.graph) ? " \u2014 " + S.itemLabels.get(p.graph) : ""))));
  if (!chosen) return show(el("h2", { text: "Shared plans" }), el("p", { class: "muted", text: "No plans in this fleet." }));
  const triples = parseNt(await getNt("plans", chosen));
  const g = graphOf(triples);
  const plan = [...g.keys()].find((s) => all(g, s, RDF_TYPE).some((o) => o.v === KB + "SharedPlan" || o.v === KB + "Plan")) || [...g.keys()].find((s) => all(g, s, KB + "hasStep").length);
  const roles = all(g, plan, KB + "hasRole").map((o) => o.v);
  const roleName = (r) => { const n = one(g, r, KB + "name"); return n ? n.v : label(r); };
  const colour = new Map(roles.map((r, i) => [r, roleColour(roleName(r), i)]));
  const steps = all(g, plan, KB + "hasStep").map((o) => o.v);
  const order = (s) => { const o = one(g, s, KB + "order"); return o ? Number(o.v) : 0; };
  steps.sort((a, b) => order(a) - order(b));
  const deps = new Map(steps.map((s) => [s, all(g, s, KB + "dependsOn").map((o) => o.v).filter((d) => steps.includes(d))]));
  const depth = new Map();
  const depthOf = (s, seen) => { if (depth.has(s)) return depth.get(s); if (seen.has(s)) return 0; seen.add(s); const d = deps.get(s).length ? 1 + Math.max(...deps.get(s).map((x) => depthOf(x, seen))) : 0; depth.set(s, d); return d; };
  const anyDeps = steps.some((s) => deps.get(s).length);
  steps.forEach((s, i) => { if (!anyDeps) depth.set(s, i); else depthOf(s, new Set()); });
  const cols = new Map();
  const pos = new Map();
  for (const s of steps) { const d = depth.get(s); const row = cols.get(d) || 0; cols.set(d, row + 1); pos.set(s, { x: 30 + d * 210, y: 30 + row * 90 }); }
  const W = Math.max(600, 60 + (Math.max(0, ...depth.values()) + 1) * 210), H = Math.max(160, 60 + Math.max(1, ...cols.values()) * 90);
  const pic = svg("svg", { width: W, height: H, role: "img", "aria-label": "Step graph of plan " + chosen });
  pic.append(svg("defs", {}, svg("marker", { id: "arrow", viewBox: "0 0 10 10", refX: "10", refY: "5", markerWidth: "7", markerHeight: "7", orient: "auto-start-reverse" }, svg("path", { d: "M0 0L10 5L0 10z", fill: "#555" }))));
  for (const s of steps) for (const d of deps.get(s)) {
    const a = pos.get(d), b = pos.get(s);
    pic.append(svg("line", { x1: a.x + 170, y1: a.y + 30, x2: b.x, y2: b.y + 30, stroke: "#555", "stroke-width": 1.5, "marker-end": "url(#arrow)" }));
  }
  for (const s of steps) {
    const p = pos.get(s);
    const by = one(g, s, KB + "performedBy");
    const col = by ? colour.get(by.v) || "#777" : "#777";
    const action = one(g, s, KB + "invokes");
    const args = all(g, s, KB + "argument").map((o) => label(o.v)).join(", ");
    pic.append(svg("g", {}, svg("rect", { x: p.x, y: p.y, width: 170, height: 60, rx: 8, fill: "#fff", stroke: col, "stroke-width": 3 }),
      svg("rect", { x: p.x, y: p.y, width: 170, height: 18, rx: 8, fill: col }),
      svg("text", { x: p.x + 8, y: p.y + 13, fill: "#fff", text: order(s) + ". " + (by ? roleName(by.v) : "anyone") }),
      svg("text", { x: p.x + 8, y: p.y + 36, text: action ? label(action.v) : "(no action)" }),
      svg("text", { x: p.x + 8, y: p.y + 52, fill: "#555", text: args.length > 26 ? args.slice(0, 25) + "\u2026" : args }),
      svg("title", { text: "step " + order(s) + ": " + (action ? label(action.v) : "") + " " + args })));
  }
  show(el("h2", { text: "Shared plans" }), el("div", { class: "toolbar" }, el("label", { for: "plan-pick" }, "Plan "), select, el("a", { href: "#/item/plans/" + encodeURIComponent(chosen) }, "item page")),
    el("p", { class: "legend" }, roles.map((r) => el("span", {}, el("span", { class: "swatch", style: null, "data-colour": colour.get(r) }), roleName(r))), anyDeps ? "Arrows: dependsOn (from the step that must finish first)." : "No dependsOn: steps in order."),
    el("div", { class: "timeline" }, pic));
  for (const sw of document.querySelectorAll(".swatch[data-colour]")) sw.style.background = sw.dataset.colour;
}

// ---------- pictures: scene ----------
// A top-down view in the robot's own frame, from the relations its live
// graph states about each object relative to the robot (no coordinates
// are shared): in front / behind / left / right give the direction,
// isNear / isFar the distance; other agents stand along the top, and
// lines show who sees, looks at, points at or reaches what. Line colours
// double as legend text, so each meets WCAG AA contrast on white.
const REL = { isInFrontOf: [0, -1], isBehind: [0, 1], isLeftOf: [-1, 0], isRightOf: [1, 0] };
const SCENE_LINES = { sees: ["#0b57d0", "", "sees"], looksAt: ["#0b57d0", "6 4", "looks at"], pointsAt: ["#b45309", "2 3", "points at"],
  focusesOn: ["#b00020", "", "focuses on"], canReach: ["#137333", "1 4", "can reach"], isOn: ["#555", "", "on"], isIn: ["#555", "4 2", "in"], isNextTo: ["#6b6b6b", "3 3", "next to"] };
async function viewScene(_, params) {
  const robots = await getJson("/robots");
  const live = robots.filter((r) => r.live_for !== null);
  const chosen = params.get("robot") || (live[0] && live[0].id) || (robots[0] && robots[0].id);
  const select = el("select", { id: "scene-robot", onchange: (e) => { location.hash = "#/scene?robot=" + encodeURIComponent(e.target.value); } },
    robots.map((r) => el("option", { value: r.id, selected: r.id === chosen }, r.id + (r.live_for !== null ? " (live)" : ""))));
  const head = [el("h2", { text: "Scene" }), el("div", { class: "toolbar" }, el("label", { for: "scene-robot" }, "Robot "), select)];
  if (!chosen) return show(...head, el("p", { class: "muted", text: "No robots." }));
  const graph = S.summary.graph_base + "live/" + chosen;
  const r = await sparql("SELECT ?s ?p ?o WHERE { GRAPH <" + graph + "> { ?s ?p ?o } }");
  const triples = ((r.results && r.results.bindings) || []).map((b) => ({ s: { t: "iri", v: b.s.value }, p: { t: "iri", v: b.p.value }, o: b.o.type === "uri" ? { t: "iri", v: b.o.value } : { t: "lit", v: b.o.value } }));
  if (!triples.length) return show(...head, el("p", { class: "muted", text: "Robot " + chosen + " has no live graph now (it expires when the robot stops writing it)." }));
  const g = graphOf(triples);
  const types = (n) => all(g, n, RDF_TYPE).map((o) => o.v);
  const isAgent = (n) => types(n).some((t) => /(Agent|Robot|Human)$/.test(t)) || ["sees", "looksAt", "pointsAt", "canReach"].some((p) => all(g, n, KB + p).length);
  const nodes = new Set();
  for (const t of triples) if (t.o.t === "iri" && t.p.v.startsWith(KB)) { nodes.add(t.s.v); nodes.add(t.o.v); }
  const agents = [...nodes].filter(isAgent);
  const me = agents.find((a) => new RegExp("[/#]" + chosen.replace(/[.*+?^${}()|[\]\\]/g, "\\$&") + "$").test(a)) || agents.find((a) => types(a).some((t) => /Robot$/.test(t))) || agents[0];
  const objects = [...nodes].filter((n) => !agents.includes(n));
  const relTo = (o, p) => me && all(g, o, KB + p).some((x) => x.v === me);
  const W = 900, H = 560, cx = W / 2, cy = H - 90;
  const pos = new Map();
  if (me) pos.set(me, { x: cx, y: cy });
  const groups = new Map();
  for (const o of objects) {
    let dx = 0, dy = 0;
    for (const [p, v] of Object.entries(REL)) if (relTo(o, p)) { dx += v[0]; dy += v[1]; }
    if (!dx && !dy) continue;
    const dist = relTo(o, "isNear") ? 170 : relTo(o, "isFar") ? 360 : 260;
    const key = dx + "," + dy + "," + dist;
    if (!groups.has(key)) groups.set(key, { dx, dy, dist, members: [] });
    groups.get(key).members.push(o);
  }
  for (const { dx, dy, dist, members } of groups.values()) {
    const n = Math.hypot(dx, dy), ux = dx / n, uy = dy / n;
    members.sort().forEach((o, j) => {
      const spread = (j - (members.length - 1) / 2) * 150;
      pos.set(o, { x: cx + ux * dist - uy * spread, y: cy + uy * dist + ux * spread });
    });
  }
  // Objects placed only by what they rest on or are in: beside their support.
  for (const o of objects) {
    if (pos.has(o)) continue;
    const support = [...all(g, o, KB + "isOn"), ...all(g, o, KB + "isIn")].find((x) => pos.has(x.v));
    if (support) { const p = pos.get(support.v); pos.set(o, { x: p.x + 30, y: p.y - 34 }); }
  }
  const rest = objects.filter((o) => !pos.has(o));
  rest.forEach((o, i) => pos.set(o, { x: 40 + i * 110, y: 40 }));
  agents.filter((a) => a !== me).forEach((a, i) => pos.set(a, { x: W - 60, y: 50 + i * 80 }));
  const pic = svg("svg", { width: W, height: H, role: "img", "aria-label": "Top-down view of what robot " + chosen + " perceives, in its own frame" });
  pic.append(svg("rect", { x: 0, y: 0, width: W, height: H, fill: "#fafafa" }));
  if (me) {
    pic.append(svg("path", { d: "M" + cx + " " + cy + " L" + (cx - 260) + " " + (cy - 450) + " L" + (cx + 260) + " " + (cy - 450) + " Z", fill: "#0b57d0", opacity: "0.07" }),
      svg("text", { x: cx + 10, y: cy - 420, fill: "#0b57d0", text: label(me) + "'s view (front is up)" }));
  }
  const pairs = new Map();
  for (const t of triples) {
    const p = localName(t.p.v);
    if (!SCENE_LINES[p] || !pos.has(t.s.v) || !pos.has(t.o.v)) continue;
    const a = pos.get(t.s.v), b = pos.get(t.o.v), [colour, dash, words] = SCENE_LINES[p];
    pic.append(svg("line", { x1: a.x, y1: a.y, x2: b.x, y2: b.y, stroke: colour, "stroke-dasharray": dash, "stroke-width": 1.5, opacity: "0.8" }, svg("title", { text: label(t.s.v) + " " + words + " " + label(t.o.v) })));
    if (agents.includes(t.s.v)) continue; // agents' lines are told apart by colour and dash (legend)
    const pair = [t.s.v, t.o.v].sort().join(" ");
    if (!pairs.has(pair)) pairs.set(pair, { a, b, names: [], colour });
    if (!pairs.get(pair).names.includes(words)) pairs.get(pair).names.push(words);
  }
  for (const { a, b, names, colour } of pairs.values()) pic.append(svg("text", { x: (a.x + b.x) / 2 + 4, y: (a.y + b.y) / 2 - 3, fill: colour, text: names.join(", ") }));
  for (const [n, p] of pos) {
    const human = types(n).some((t) => /Human$/.test(t));
    const hidden = all(g, n, KB + "isVisible").some((o) => o.v === "false");
    const shape = agents.includes(n)
      ? svg("circle", { cx: p.x, cy: p.y, r: n === me ? 18 : 14, fill: human ? "#e8710a" : "#0b57d0" })
      : svg("rect", { x: p.x - 12, y: p.y - 12, width: 24, height: 24, rx: 3, fill: "#fff", stroke: hidden ? "#999" : "#333", "stroke-dasharray": hidden ? "3 3" : "" });
    pic.append(svg("g", {}, shape, svg("text", { x: p.x + 20, y: p.y + 4, fill: hidden ? "#777" : "#1d1d1f", text: label(n) + (hidden ? " (not visible)" : "") }),
      svg("title", { text: n + " " + types(n).map(localName).join(", ") })));
  }
  show(...head, el("p", { class: "legend" }, "In " + (me ? label(me) : "the robot") + "'s frame, front up, from its relations (in front, behind, left, right; near, far). ",
    el("span", {}, "\u25cf agents (blue robot, orange human), \u25a1 objects (dashed: not visible). Lines: "),
    Object.values(SCENE_LINES).map(([c, d, w]) => el("span", { class: "line-key", "data-colour": c }, w + (d ? " (dashed)" : "")))),
    el("div", { class: "timeline" }, pic), el("h3", { text: "Triples of the live graph" }), el("ul", {}, triples.map((t) => el("li", {}, tripleNode(t)))));
  for (const k of document.querySelectorAll(".line-key[data-colour]")) k.style.color = k.dataset.colour;
}

// ---------- pictures: experiences ----------
async function viewExperiences() {
  const q = prefixes() + `SELECT ?skill ?grasp (COUNT(?s) AS ?n) (SUM(IF(?outcome = kb:Success, 1, 0)) AS ?ok) WHERE {
  ?s a kb:Situation ; kb:skill ?skill ; kb:outcome ?outcome .
  OPTIONAL { ?s kb:graspType ?grasp }
} GROUP BY ?skill ?grasp ORDER BY ?skill ?grasp`;
  const r = await sparql(q);
  const rows = ((r.results && r.results.bindings) || []).map((b) => ({ skill: label(b.skill.value), grasp: b.grasp ? label(b.grasp.value) : "no grasp type", n: Number(b.n.value), ok: Number(b.ok ? b.ok.value : 0) }));
  if (!rows.length) return show(el("h2", { text: "Experiences" }), el("p", { class: "muted", text: "No experiences with a skill and an outcome yet." }));
  const W = 760, row = 30, H = rows.length * row + 40;
  const pic = svg("svg", { width: W, height: H, role: "img", "aria-label": "Success rate per skill and grasp" });
  pic.append(svg("text", { x: 250, y: 14, fill: "#555", text: "success rate (successes / tries)" }));
  rows.forEach((x, i) => {
    const y = 24 + i * row, rate = x.n ? x.ok / x.n : 0;
    pic.append(svg("text", { x: 6, y: y + 15, text: x.skill + " \u00b7 " + x.grasp }),
      svg("rect", { x: 250, y, width: 400, height: 20, fill: "#eee" }),
      svg("rect", { x: 250, y, width: 400 * rate, height: 20, fill: rate >= 0.5 ? "#137333" : "#b00020" }),
      svg("text", { x: 660, y: y + 15, text: Math.round(rate * 100) + "% (" + x.ok + "/" + x.n + ")" }));
  });
  show(el("h2", { text: "Experiences: success per skill and grasp" }), el("div", { class: "timeline" }, pic),
    el("table", { "aria-label": "Success rates" }, el("thead", {}, el("tr", {}, ["Skill", "Grasp", "Tries", "Successes", "Rate"].map((h) => el("th", { scope: "col", text: h })))),
      el("tbody", {}, rows.map((x) => el("tr", {}, el("td", { text: x.skill }), el("td", { text: x.grasp }), el("td", { class: "num", text: String(x.n) }), el("td", { class: "num", text: String(x.ok) }), el("td", { class: "num", text: Math.round(100 * x.ok / x.n) + "%" }))))));
}

// ---------- SPARQL ----------
const DEFAULT_QUERY = `SELECT ?item ?robot WHERE {
  GRAPH ?item { { ?x prov:wasAttributedTo ?robot } UNION { ?x a kb:Situation ; kb:performedBy ?robot } }
} ORDER BY ?item LIMIT 100`;
async function viewSparql() {
  const area = el("textarea", { id: "sparql-query", rows: "12", spellcheck: "false", "aria-describedby": "sparql-help" }, sessionStorage.getItem("fleetkb-query") || prefixes() + DEFAULT_QUERY);
  const out = el("div", { id: "sparql-out" });
  const busy = el("span", { id: "busy", role: "status", "aria-live": "polite" });
  const run = el("button", { type: "button", class: "primary", id: "sparql-run" }, "Run query");
  async function go() {
    sessionStorage.setItem("fleetkb-query", area.value);
    run.disabled = true;
    area.removeAttribute("aria-invalid");
    busy.textContent = "Running\u2026";
    busy.className = "busy";
    const t0 = performance.now();
    try {
      const r = await sparql(area.value);
      const ms = Math.round(performance.now() - t0);
      if (r.results) {
        const vars = r.head.vars || [];
        out.replaceChildren(el("p", { class: "muted", text: r.results.bindings.length + " rows in " + ms + " ms" }),
          el("table", { "aria-label": "Query results" }, el("thead", {}, el("tr", {}, vars.map((v) => el("th", { scope: "col", text: v })))),
            el("tbody", {}, r.results.bindings.map((b) => el("tr", {}, vars.map((v) => el("td", {}, sparqlTerm(b[v]))))))));
      } else if ("boolean" in r) out.replaceChildren(el("p", { text: "Answer: " + r.boolean }));
      else out.replaceChildren(el("pre", { text: r.text }));
    } catch (e) {
      area.setAttribute("aria-invalid", "true");
      out.replaceChildren(errorBox(e, "The query failed"));
      selectErrorLine(area, e);
    } finally {
      run.disabled = false;
      busy.textContent = "";
      busy.className = "";
    }
  }
  run.addEventListener("click", go);
  area.addEventListener("keydown", (e) => { if (e.key === "Enter" && (e.ctrlKey || e.metaKey)) { e.preventDefault(); go(); } });
  const addPrefix = (p) => el("button", { type: "button", onclick: () => { if (!area.value.includes("PREFIX " + p + ":")) area.value = "PREFIX " + p + ": <" + PREFIXES[p] + ">\n" + area.value; } }, p + ":");
  show(el("h2", { text: "SPARQL" }), el("p", { id: "sparql-help", class: "muted", text: "The default graph is every item, the inferred graph and the live graphs; each item is also a named graph. Ctrl+Enter runs. IRIs show as labels (hover for the IRI)." }),
    el("label", { for: "sparql-query" }, "Query"), area,
    el("div", { class: "toolbar" }, run, busy, el("span", { class: "muted" }, "Add prefix:"), Object.keys(PREFIXES).map(addPrefix)), out);
}

// ---------- activity ----------
function viewActivity() {
  const describe = (e) => e.event === "commit" ? [el("strong", { text: e.author }), " committed ", el("code", { text: short(e.commit) }), ": " + e.message.split("\n")[0] + " ", (e.items || []).slice(0, 5).map((k) => [itemLink(k), " "])]
    : e.event === "conflict" ? [el("span", { class: "tag conflict" }, "conflict"), " ", el("a", { href: "#/conflict/" + e.id }, "Conflict " + e.id), " on " + e.kind + "/" + e.item + " from robot " + e.robot]
    : e.event === "resolved" ? [el("span", { class: "tag resolved" }, "resolved"), " ", el("a", { href: "#/conflict/" + e.id }, "Conflict " + e.id), " by " + e.by + " (" + e.take + ")"]
    : [e.event];
  show(el("h2", { text: "Live activity" }), el("p", { class: "muted", text: "Events from /events since this tab signed in, newest first." }),
    S.events.length ? el("ul", { id: "activity" }, S.events.map((e) => el("li", {}, el("span", { class: "muted", text: when(e.received) + " " }), describe(e)))) : el("p", { class: "muted", text: "Nothing yet." }));
}

// ---------- start ----------
window.addEventListener("hashchange", route);
document.addEventListener("DOMContentLoaded", async () => {
  document.getElementById("sign-out").addEventListener("click", signOut);
  const form = document.getElementById("sign-in-form");
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const err = document.getElementById("sign-in-error");
    err.textContent = "";
    try {
      await signIn(document.getElementById("token").value.trim());
      await route();
    } catch (x) {
      S.token = null;
      err.textContent = x.status === 401 ? "The hub does not know this token." : x.message;
    }
  });
  const saved = sessionStorage.getItem("fleetkb-token");
  if (saved) {
    try { await signIn(saved); await route(); return; } catch (_) { sessionStorage.removeItem("fleetkb-token"); S.token = null; }
  }
  document.getElementById("sign-in").hidden = false;
  document.getElementById("token").focus();
});
