// The page at `/` (server/src/web.rs): runs a document on the service's routes and shows the
// answer drawn. Plain browser JavaScript, no dependencies: every request goes to this origin.
"use strict";

const $ = (id) => document.getElementById(id);

/** The route of each analysis. */
const ROUTES = {
  simulate: "/v1/simulate",
  compare: "/v1/compare",
  "danger-zone": "/v1/danger-zone",
  tank: "/v1/tank",
  stability: "/v1/stability",
  "monte-carlo": "/v1/monte-carlo",
};

/** The campaign job running now, and whether its cancellation was asked for. */
let campaign = null;

let examples = [];
let blobs = [];

/** Where the tab keeps the service's token (`slosh serve --token-file`) between loads. */
const TOKEN_KEY = "slosh-token";

/**
 * A token given in the address as `#token=…` (a fragment: never sent to the service nor
 * logged), kept for the tab and taken out of the address at once.
 */
function takeTokenFromAddress() {
  const m = /^#token=(.+)$/.exec(location.hash);
  if (!m) return;
  sessionStorage.setItem(TOKEN_KEY, decodeURIComponent(m[1]));
  history.replaceState(null, "", location.pathname + location.search);
}

/**
 * `fetch` of one of the service's routes, with the tab's token if it has one; a 401 shows the
 * token field.
 */
async function api(path, init = {}) {
  const headers = new Headers(init.headers || {});
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) headers.set("authorization", `Bearer ${token}`);
  const r = await fetch(path, { ...init, headers });
  if (r.status === 401) $("token-row").hidden = false;
  return r;
}

/** Lists the bundled examples in the chooser. */
async function loadExamples() {
  const r = await api("/v1/examples");
  if (r.status === 401) throw await problemOf(r);
  if (!r.ok) throw new Error(`GET /v1/examples answered ${r.status}`);
  examples = await r.json();
  for (const e of examples) {
    const o = document.createElement("option");
    o.value = e.name;
    o.textContent = `${e.name} (${e.analysis})`;
    $("example").append(o);
  }
}

/** Puts example `name`'s document in the editor; false if there is no such example. */
async function choose(name) {
  const e = examples.find((x) => x.name === name);
  if (!e) return false;
  $("example").value = name;
  $("analysis").value = e.analysis;
  $("description").textContent = e.description;
  const r = await api(`/v1/examples/${encodeURIComponent(name)}`);
  if (!r.ok) throw new Error(`GET /v1/examples/${name} answered ${r.status}`);
  $("document").value = pretty(await r.json());
  history.replaceState(null, "", `?example=${encodeURIComponent(name)}`);
  return true;
}

/** The analysis a pasted document is for, told by its fields (null: not a document here). */
function analysisOf(doc) {
  if (!doc || typeof doc !== "object" || Array.isArray(doc)) return null;
  if ("variants" in doc) return "compare";
  if ("shape" in doc && "fills" in doc) return "tank";
  if ("runs" in doc && "seed" in doc) return "monte-carlo";
  if ("scenario" in doc && "loop" in doc) return "stability";
  if ("scenario" in doc || "modes" in doc || "sweep" in doc || "burn" in doc) return "danger-zone";
  return "simulate";
}

/** A document edited or pasted: no longer the example, and its analysis chosen for it. */
function edited() {
  $("example").value = "";
  $("description").textContent = "";
  history.replaceState(null, "", location.pathname);
  try {
    const kind = analysisOf(JSON.parse($("document").value));
    if (kind) $("analysis").value = kind;
  } catch {
    // Not JSON (yet): Run says so.
  }
}

function status(text) {
  $("status").textContent = text;
}

function setState(state) {
  $("plot").dataset.state = state;
}

/** Shows a problem document (RFC 9457): title, detail, and each field error at its pointer. */
function showProblem(p) {
  const box = $("problem");
  box.replaceChildren();
  const title = document.createElement("strong");
  title.textContent = p.status ? `${p.status} — ${p.title}` : p.title;
  box.append(title);
  if (p.detail) {
    const d = document.createElement("div");
    d.textContent = p.detail;
    box.append(d);
  }
  if (Array.isArray(p.errors) && p.errors.length) {
    const ul = document.createElement("ul");
    for (const e of p.errors) {
      const li = document.createElement("li");
      const code = document.createElement("code");
      code.textContent = e.pointer || "(the document)";
      li.append(code, ` ${e.message}`);
      ul.append(li);
    }
    box.append(ul);
  }
  box.hidden = false;
}

async function problemOf(response) {
  try {
    return await response.json();
  } catch {
    return { status: response.status, title: response.statusText || "The service refused the request" };
  }
}

/** JSON indented by two, with arrays of numbers (vectors, quaternions) on one line. */
function pretty(value) {
  return JSON.stringify(value, null, 2).replace(/\[\s*(-?[\d.eE+-]+(?:,\s*-?[\d.eE+-]+)*)\s*\]/g, (_, items) =>
    `[${items.split(/,\s*/).join(", ")}]`,
  );
}

/** The answer with long arrays (time series) shown by their length, for reading. */
function condensed(value) {
  if (Array.isArray(value)) {
    if (value.length > 8 && value.every((v) => typeof v === "number" || Array.isArray(v))) {
      return `[${value.length} values]`;
    }
    return value.map(condensed);
  }
  if (value && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) out[k] = condensed(v);
    return out;
  }
  return value;
}

/** A download link for `text`. */
function offer(id, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  blobs.push(url);
  $(id).href = url;
}

/** Puts the SVG answer on the page and lets the reader zoom and pan it. */
function draw(text) {
  const parsed = new DOMParser().parseFromString(text, "image/svg+xml");
  const svg = parsed.documentElement;
  if (svg.nodeName !== "svg") throw new Error("the plot is not an SVG document");
  const node = document.importNode(svg, true);
  $("plot").replaceChildren(node);
  zoomable(node);
  $("plot").dataset.lines = String(node.querySelectorAll("polyline").length);
}

/** Wheel zooms about the pointer, a drag pans, a double-click shows the whole figure. */
function zoomable(svg) {
  const v = svg.viewBox.baseVal;
  const home = [v.x, v.y, v.width, v.height];
  if (!(home[2] > 0 && home[3] > 0)) return;
  let box = home.slice();
  const apply = () => svg.setAttribute("viewBox", box.join(" "));
  const at = (ev) => {
    const r = svg.getBoundingClientRect();
    return [box[0] + ((ev.clientX - r.left) / r.width) * box[2], box[1] + ((ev.clientY - r.top) / r.height) * box[3]];
  };
  svg.addEventListener(
    "wheel",
    (ev) => {
      ev.preventDefault();
      const [x, y] = at(ev);
      const f = Math.min(Math.exp(ev.deltaY * 0.0015), home[2] / box[2]);
      box = [x - (x - box[0]) * f, y - (y - box[1]) * f, box[2] * f, box[3] * f];
      apply();
    },
    { passive: false },
  );
  let drag = null;
  svg.addEventListener("pointerdown", (ev) => {
    drag = { x: ev.clientX, y: ev.clientY, box: box.slice() };
    svg.setPointerCapture(ev.pointerId);
  });
  svg.addEventListener("pointermove", (ev) => {
    if (!drag) return;
    const r = svg.getBoundingClientRect();
    box[0] = drag.box[0] - ((ev.clientX - drag.x) / r.width) * box[2];
    box[1] = drag.box[1] - ((ev.clientY - drag.y) / r.height) * box[3];
    apply();
  });
  svg.addEventListener("pointerup", () => (drag = null));
  svg.addEventListener("dblclick", () => {
    box = home.slice();
    apply();
  });
}

/** A download link for a response's bytes (fetched with the tab's token). */
async function offerResponse(id, response) {
  const url = URL.createObjectURL(await response.blob());
  blobs.push(url);
  $(id).href = url;
  $(id).hidden = false;
}

const pause = (ms) => new Promise((done) => setTimeout(done, ms));

/**
 * A campaign as a job: POST it, follow its progress (each status request waits up to a second
 * for the job to finish), then show the answer, draw its bands and histograms, and offer the
 * JSON and the per-run table (Parquet). Cancel deletes the job: its runs stop.
 */
async function runCampaign(body, started) {
  const r = await api(ROUTES["monte-carlo"], { method: "POST", headers: { "content-type": "application/json" }, body });
  if (r.status !== 202) {
    showProblem(await problemOf(r));
    setState("error");
    status("monte-carlo: refused");
    return;
  }
  let job = await r.json();
  campaign = { url: job.url, cancel: false };
  $("cancel").hidden = false;
  while (job.status === "queued" || job.status === "running") {
    status(`monte-carlo: ${job.status}, ${job.completed} of ${job.runs} runs`);
    $("plot").dataset.progress = `${job.completed}/${job.runs}`;
    const deleting = campaign.cancel;
    const s = deleting ? await api(job.url, { method: "DELETE" }) : await api(`${job.url}?wait=1`);
    if (!s.ok) {
      showProblem(await problemOf(s));
      setState("error");
      status("monte-carlo: the job is gone");
      return;
    }
    job = await s.json();
    // DELETE answers the job's last status and forgets it: it is over, done or cancelled.
    if (deleting && job.status !== "done") job.status = "cancelled";
    if (job.status === "running") await pause(100);
  }
  $("cancel").hidden = true;
  $("plot").dataset.progress = `${job.completed}/${job.runs}`;
  if (job.status !== "done") {
    setState(job.status === "cancelled" ? "cancelled" : "error");
    if (job.error) showProblem({ title: `The campaign ${job.status}`, detail: job.error });
    status(`monte-carlo: ${job.status} after ${job.completed} of ${job.runs} runs`);
    return;
  }
  $("answer").textContent = pretty(condensed(job.answer));
  $("answer").hidden = false;
  offer("download-json", JSON.stringify(job.answer), "application/json");
  const [figure, table] = await Promise.all([api(`${job.url}/figure.svg`), api(`${job.url}/runs.parquet`)]);
  if (table.ok) await offerResponse("download-parquet", table);
  if (!figure.ok) {
    showProblem(await problemOf(figure));
    setState("error");
  } else {
    const svg = await figure.text();
    draw(svg);
    offer("download-svg", svg, "image/svg+xml");
    setState("done");
  }
  $("downloads").hidden = false;
  status(`monte-carlo: answered in ${((performance.now() - started) / 1000).toFixed(2)} s, ${job.completed} runs`);
}

/** Runs the document on its analysis' route: the answer (JSON) and its picture (SVG). */
async function run() {
  $("problem").hidden = true;
  let doc;
  try {
    doc = JSON.parse($("document").value);
  } catch (e) {
    showProblem({ title: "The document is not JSON", detail: e.message });
    setState("error");
    return;
  }
  const analysis = $("analysis").value;
  const route = ROUTES[analysis];
  const body = JSON.stringify(doc);
  const post = (query) =>
    api(route + query, { method: "POST", headers: { "content-type": "application/json" }, body });
  blobs.forEach((u) => URL.revokeObjectURL(u));
  blobs = [];
  $("run").disabled = true;
  $("downloads").hidden = true;
  $("download-parquet").hidden = true;
  $("download-csv").hidden = true;
  $("answer").hidden = true;
  setState("running");
  status(`running ${analysis}…`);
  const started = performance.now();
  try {
    if (analysis === "monte-carlo") {
      await runCampaign(body, started);
      return;
    }
    const [answer, picture] = await Promise.all([post(""), post("?format=svg")]);
    if (!answer.ok) {
      showProblem(await problemOf(answer));
      setState("error");
      status(`${analysis}: refused`);
      return;
    }
    const text = await answer.text();
    // The summary first (a run's peaks, a compare's ranking come after the series otherwise).
    const json = JSON.parse(text);
    const shown = json && json.summary ? { summary: json.summary, ...json } : json;
    $("answer").textContent = pretty(condensed(shown));
    $("answer").hidden = false;
    offer("download-json", text, "application/json");
    if (!picture.ok) {
      showProblem(await problemOf(picture));
      setState("error");
    } else {
      const svg = await picture.text();
      draw(svg);
      offer("download-svg", svg, "image/svg+xml");
      setState("done");
    }
    $("download-csv").hidden = analysis !== "simulate";
    $("downloads").hidden = false;
    status(`${analysis}: answered in ${((performance.now() - started) / 1000).toFixed(2)} s`);
  } catch (e) {
    showProblem({ title: "The service did not answer", detail: String(e) });
    setState("error");
  } finally {
    $("run").disabled = false;
  }
}

/** The CSV of a simulation, asked for when the link is clicked (one row per sample). */
async function downloadCsv(ev) {
  ev.preventDefault();
  const r = await api(`${ROUTES.simulate}?format=csv`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: $("document").value,
  });
  if (!r.ok) {
    showProblem(await problemOf(r));
    return;
  }
  const url = URL.createObjectURL(await r.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = "result.csv";
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function start() {
  takeTokenFromAddress();
  $("token").addEventListener("change", async (ev) => {
    sessionStorage.setItem(TOKEN_KEY, ev.target.value.trim());
    $("problem").hidden = true;
    if (!examples.length) await boot();
  });
  $("run").addEventListener("click", run);
  $("cancel").addEventListener("click", () => {
    if (campaign) campaign.cancel = true;
    $("cancel").hidden = true;
    status("monte-carlo: cancelling…");
  });
  $("download-csv").addEventListener("click", downloadCsv);
  $("document").addEventListener("input", edited);
  $("example").addEventListener("change", async (ev) => {
    if (ev.target.value) await choose(ev.target.value);
    else history.replaceState(null, "", location.pathname);
  });
  await boot();
}

/** Lists the examples and runs the one the address asks for (or shows the first). */
async function boot() {
  try {
    await loadExamples();
    const asked = new URLSearchParams(location.search).get("example");
    if (asked) {
      if (await choose(asked)) {
        await run();
      } else {
        const names = examples.map((e) => e.name).join(", ");
        showProblem({ title: "No such example", detail: `no example \`${asked}\`: the examples are ${names}` });
        setState("error");
      }
    } else {
      await choose(examples[0].name);
    }
  } catch (e) {
    showProblem(e instanceof Error ? { title: "The page could not start", detail: String(e) } : e);
    setState("error");
  }
}

start();
