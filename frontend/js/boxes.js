// Box editor: per scanner, the include and exclude boxes as number fields and on a top view
// of the scanner's current points. Writes go through PUT /api/v1/boxes; a refusal shows the
// backend's message next to the field it names (or under the editor).
//
// Coordinates are a ScanBox's own (lru_core/config/preprocess.py): x forward, and the second
// axis y (horizontal scanner) or z (vertical scanner), in the vessel frame (the scanner's
// levelled plane, heading removed) or the target frame L.

import { get, put, errorFields } from "./api.js";

const FIELDS = ["x_min_m", "x_max_m", "second_min_m", "second_max_m"];
const HANDLE_PX = 9;
const MIN_SIZE_M = 0.3;

const round2 = (v) => Math.round(v * 100) / 100;

export class BoxEditor {
  constructor({ auth, log }) {
    this.auth = auth;
    this.log = log;
    this.el = {
      scanner: document.getElementById("box-scanner"),
      view: document.getElementById("box-view-frame"),
      kind: document.getElementById("box-draw-kind"),
      canvas: document.getElementById("box-canvas"),
      list: document.getElementById("box-list"),
      apply: document.getElementById("box-apply"),
      revert: document.getElementById("box-revert"),
      addInc: document.getElementById("box-add-include"),
      addExc: document.getElementById("box-add-exclude"),
      message: document.getElementById("box-message"),
    };
    this.saved = {};       // scanner -> boxes as the backend has them
    this.draft = {};       // scanner -> boxes being edited
    this.dirty = {};       // scanner -> bool
    this.points = null;    // latest /scene/points answer for the selected scanner
    this.view = null;      // {cx, cy, scale} world->canvas
    this.selected = -1;
    this.drag = null;
    this.fieldErrors = {}; // "index.field" -> message

    this.el.scanner.addEventListener("change", () => { this.selected = -1; this.view = null; this.render(); this.refreshPoints(); });
    this.el.view.addEventListener("change", () => { this.view = null; this.renderCanvas(); });
    this.el.apply.addEventListener("click", () => this.apply());
    this.el.revert.addEventListener("click", () => this.revert());
    this.el.addInc.addEventListener("click", () => this.addBox("include"));
    this.el.addExc.addEventListener("click", () => this.addBox("exclude"));
    const c = this.el.canvas;
    c.addEventListener("pointerdown", (e) => this.onDown(e));
    c.addEventListener("pointermove", (e) => this.onMove(e));
    c.addEventListener("pointerup", (e) => this.onUp(e));
    c.addEventListener("pointercancel", (e) => this.onUp(e));
    c.addEventListener("pointerenter", () => { this.hover = true; });
    c.addEventListener("pointerleave", () => { this.hover = false; });
    setInterval(() => { if (this.isVisible()) this.refreshPoints(); }, 1000);
  }

  get scanner() { return this.el.scanner.value; }
  get boxes() { return this.draft[this.scanner] || []; }
  isVisible() { return this.el.canvas.offsetParent !== null; }
  secondAxis() { return (this.points && this.points.second_axis) || (this.scanner.startsWith("vert") ? "z" : "y"); }

  async load() {
    let data;
    try {
      data = await get("/boxes");
    } catch (e) {
      this.showMessage(`boxes: ${e.message}`, true);
      return;
    }
    this.setSaved(normaliseBoxes(data));
  }

  /** Boxes from the backend (GET answer, or a scene/stream update): keeps unsaved edits. */
  setSaved(byScanner) {
    this.saved = byScanner;
    const names = Object.keys(byScanner);
    const sel = this.el.scanner;
    if ([...sel.options].map((o) => o.value).join() !== names.join()) {
      const keep = sel.value;
      sel.innerHTML = "";
      for (const n of names) sel.add(new Option(n, n));
      if (names.includes(keep)) sel.value = keep;
    }
    for (const n of names) {
      if (!this.dirty[n]) this.draft[n] = structuredClone(byScanner[n]);
    }
    this.render();
    this.refreshPoints();
  }

  async refreshPoints() {
    const s = this.scanner;
    if (!s) return;
    try {
      this.points = await get(`/scene/points?scanner=${encodeURIComponent(s)}`);
    } catch (e) {
      this.points = null;
    }
    this.renderCanvas();
  }

  markDirty() {
    this.dirty[this.scanner] = true;
    this.fieldErrors = {};
    this.showMessage("unsaved changes: apply to send them to the LRU", false);
    this.render();
  }

  addBox(kind) {
    const b = this.boxes;
    const frame = this.el.view.value;
    b.push({ kind, frame, x_min_m: 8, x_max_m: 10, second_min_m: -1, second_max_m: 1, name: null });
    this.draft[this.scanner] = b;
    this.selected = b.length - 1;
    this.markDirty();
  }

  revert() {
    const s = this.scanner;
    this.draft[s] = structuredClone(this.saved[s] || []);
    this.dirty[s] = false;
    this.fieldErrors = {};
    this.selected = -1;
    this.showMessage("", false);
    this.render();
  }

  async apply() {
    const s = this.scanner;
    const boxes = this.boxes.map(cleanBox);
    this.fieldErrors = {};
    try {
      const res = await put("/boxes", { scanner: s, boxes });
      this.dirty[s] = false;
      const byScanner = normaliseBoxes(res);
      if (Object.keys(byScanner).length) this.setSaved({ ...this.saved, ...byScanner });
      else this.setSaved({ ...this.saved, [s]: boxes });
      this.showMessage(`boxes of ${s} applied (${boxes.length})`, false);
    } catch (e) {
      for (const { path, msg } of errorFields(e)) {
        const m = /boxes\.(\d+)(?:\.(\w+))?/.exec(path);
        if (m) this.fieldErrors[`${m[1]}.${FIELDS.includes(m[2]) ? m[2] : "box"}`] = msg;
      }
      this.showMessage(`refused: ${e.message}`, true);
      this.render();
    }
  }

  showMessage(text, isError) {
    const m = this.el.message;
    m.textContent = text;
    m.classList.toggle("error", !!isError);
  }

  // ---- list of boxes with number fields ----
  render() {
    const list = this.el.list;
    list.innerHTML = "";
    const second = this.secondAxis();
    this.boxes.forEach((b, i) => {
      const item = document.createElement("div");
      item.className = "box-item" + (i === this.selected ? " selected" : "");
      item.dataset.kind = b.kind;
      item.setAttribute("data-testid", `box-${i}`);
      const head = document.createElement("div");
      head.className = "head";
      head.append(
        select(["include", "exclude"], b.kind, (v) => { b.kind = v; this.markDirty(); }, `box-${i}-kind`),
        select(["vessel", "target"], b.frame, (v) => { b.frame = v; this.markDirty(); }, `box-${i}-frame`),
      );
      const name = document.createElement("input");
      name.placeholder = "name";
      name.value = b.name || "";
      name.setAttribute("data-testid", `box-${i}-name`);
      name.addEventListener("change", () => { b.name = name.value || null; this.markDirty(); });
      const rm = document.createElement("button");
      rm.textContent = "✕";
      rm.title = "remove this box (apply to send)";
      rm.setAttribute("data-testid", `box-${i}-remove`);
      rm.addEventListener("click", () => { this.boxes.splice(i, 1); this.selected = -1; this.markDirty(); });
      head.append(name, rm);
      const fields = document.createElement("div");
      fields.className = "fields";
      for (const f of FIELDS) {
        const lab = document.createElement("label");
        lab.textContent = f.replace(/_m$/, "").replace("second", second).replace("_", " ") + ", m";
        const inp = document.createElement("input");
        inp.type = "number";
        inp.step = "0.1";
        inp.value = b[f];
        inp.setAttribute("data-testid", `box-${i}-${f}`);
        inp.addEventListener("change", () => { b[f] = Number(inp.value); this.selected = i; this.markDirty(); });
        lab.appendChild(inp);
        fields.appendChild(lab);
      }
      item.append(head, fields);
      for (const f of [...FIELDS, "box"]) {
        const err = this.fieldErrors[`${i}.${f}`];
        if (err) {
          const e = document.createElement("div");
          e.className = "error field-error";
          e.setAttribute("data-testid", `box-${i}-${f}-error`);
          e.textContent = f === "box" ? err : `${f}: ${err}`;
          item.appendChild(e);
        }
      }
      item.addEventListener("pointerdown", () => { if (this.selected !== i) { this.selected = i; this.renderCanvas(); } });
      list.appendChild(item);
    });
    this.el.apply.textContent = this.dirty[this.scanner] ? "apply ●" : "apply";
    this.auth.setReason("box-apply", this.dirty[this.scanner] ? "" : "no unsaved changes to apply");
    this.renderCanvas();
  }

  // ---- top view ----
  toCanvas(a, b) {
    const { cx, cy, scale, w, h } = this.view;
    // Horizontal scanner: x forward up, y (port) left, as seen from above.
    // Vertical scanner: x forward right, z up, as seen from starboard.
    if (this.secondAxis() === "y") return [w / 2 - (b - cy) * scale, h / 2 - (a - cx) * scale];
    return [w / 2 + (a - cx) * scale, h / 2 - (b - cy) * scale];
  }

  toWorld(px, py) {
    const { cx, cy, scale, w, h } = this.view;
    if (this.secondAxis() === "y") return [cx + (h / 2 - py) / scale, cy + (w / 2 - px) / scale];
    return [cx + (px - w / 2) / scale, cy + (h / 2 - py) / scale];
  }

  framePoints() {
    const p = this.points;
    if (!p) return [];
    return (this.el.view.value === "target" ? p.target : p.vessel) || [];
  }

  fitView() {
    const c = this.el.canvas;
    const w = c.width, h = c.height;
    let amin = Infinity, amax = -Infinity, bmin = Infinity, bmax = -Infinity;
    const grow = (a, b) => { amin = Math.min(amin, a); amax = Math.max(amax, a); bmin = Math.min(bmin, b); bmax = Math.max(bmax, b); };
    for (const [a, b] of this.framePoints()) grow(a, b);
    for (const bx of this.boxes) if (bx.frame === this.el.view.value) { grow(bx.x_min_m, bx.second_min_m); grow(bx.x_max_m, bx.second_max_m); }
    if (!Number.isFinite(amin)) { amin = 0; amax = 20; bmin = -10; bmax = 10; }
    grow(0, 0); // keep the LRU in view
    const spanA = Math.max(amax - amin, 2) * 1.1, spanB = Math.max(bmax - bmin, 2) * 1.1;
    const horiz = this.secondAxis() === "y";
    const scale = horiz ? Math.min(h / spanA, w / spanB) : Math.min(w / spanA, h / spanB);
    this.view = { cx: (amin + amax) / 2, cy: (bmin + bmax) / 2, scale, w, h };
  }

  renderCanvas() {
    const c = this.el.canvas;
    const ctx = c.getContext("2d");
    const css = getComputedStyle(document.documentElement);
    // Never move the view under the operator's pointer (aiming or dragging).
    if (!this.view || (!this.drag && !this.hover && this.needsRefit())) this.fitView();
    ctx.fillStyle = css.getPropertyValue("--canvas-bg");
    ctx.fillRect(0, 0, c.width, c.height);
    // the LRU origin
    const [ox, oy] = this.toCanvas(0, 0);
    ctx.strokeStyle = css.getPropertyValue("--fg-dim");
    ctx.beginPath(); ctx.arc(ox, oy, 4, 0, 2 * Math.PI); ctx.stroke();
    // points
    // points: kept ones in the point colour, dropped ones (outside the boxes) dim
    const cls = (this.points && this.points.point_class) || [];
    const kept = css.getPropertyValue("--canvas-point"), dropped = css.getPropertyValue("--fg-dim");
    this.framePoints().forEach(([a, b], i) => {
      const [x, y] = this.toCanvas(a, b);
      ctx.fillStyle = cls[i] === 0 ? dropped : kept;
      ctx.fillRect(x - 1, y - 1, cls[i] === 2 ? 3 : 2, cls[i] === 2 ? 3 : 2);
    });
    // boxes of the shown frame
    this.boxes.forEach((bx, i) => {
      if (bx.frame !== this.el.view.value) return;
      const [x0, y0] = this.toCanvas(bx.x_min_m, bx.second_min_m);
      const [x1, y1] = this.toCanvas(bx.x_max_m, bx.second_max_m);
      const col = css.getPropertyValue(bx.kind === "include" ? "--canvas-include" : "--canvas-exclude");
      ctx.strokeStyle = col;
      ctx.lineWidth = i === this.selected ? 2.5 : 1.5;
      ctx.setLineDash(bx.kind === "exclude" ? [5, 3] : []);
      ctx.strokeRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
      ctx.setLineDash([]);
      if (i === this.selected) {
        ctx.fillStyle = col;
        for (const [hx, hy] of [[x0, y0], [x1, y1], [x0, y1], [x1, y0]]) ctx.fillRect(hx - 4, hy - 4, 8, 8);
      }
    });
    ctx.lineWidth = 1;
  }

  needsRefit() {
    const { w, h } = this.view;
    for (const [a, b] of this.framePoints()) {
      const [x, y] = this.toCanvas(a, b);
      if (x < 0 || y < 0 || x > w || y > h) return true;
    }
    return false;
  }

  canvasXY(e) {
    const r = this.el.canvas.getBoundingClientRect();
    return [((e.clientX - r.left) * this.el.canvas.width) / r.width, ((e.clientY - r.top) * this.el.canvas.height) / r.height];
  }

  /** The selected box's corner or body under the pointer: only a selected box moves or sizes,
   * so a drag inside an (unselected) include box draws a new box, e.g. a blanking zone. */
  hit(px, py) {
    const sel = this.selected;
    if (sel < 0 || !this.boxes[sel] || this.boxes[sel].frame !== this.el.view.value) return null;
    for (const i of [sel]) {
      const b = this.boxes[i];
      const corners = { a0b0: this.toCanvas(b.x_min_m, b.second_min_m), a1b1: this.toCanvas(b.x_max_m, b.second_max_m),
        a0b1: this.toCanvas(b.x_min_m, b.second_max_m), a1b0: this.toCanvas(b.x_max_m, b.second_min_m) };
      for (const [name, [x, y]] of Object.entries(corners)) {
        if (Math.abs(px - x) <= HANDLE_PX && Math.abs(py - y) <= HANDLE_PX) return { i, mode: "corner", corner: name };
      }
      const [wa, wb] = this.toWorld(px, py);
      if (wa >= b.x_min_m && wa <= b.x_max_m && wb >= b.second_min_m && wb <= b.second_max_m) return { i, mode: "move" };
    }
    return null;
  }

  boxAt(a, b) {
    let best = -1, bestArea = Infinity;
    this.boxes.forEach((bx, i) => {
      if (bx.frame !== this.el.view.value) return;
      if (a < bx.x_min_m || a > bx.x_max_m || b < bx.second_min_m || b > bx.second_max_m) return;
      const area = (bx.x_max_m - bx.x_min_m) * (bx.second_max_m - bx.second_min_m);
      if (area < bestArea) { best = i; bestArea = area; }
    });
    return best;
  }

  onDown(e) {
    if (!this.view) return;
    this.el.canvas.setPointerCapture(e.pointerId);
    const [px, py] = this.canvasXY(e);
    const [wa, wb] = this.toWorld(px, py);
    const h = this.hit(px, py);
    if (h) {
      this.selected = h.i;
      this.drag = { ...h, startA: wa, startB: wb, orig: { ...this.boxes[h.i] } };
    } else {
      const b = { kind: this.el.kind.value, frame: this.el.view.value, x_min_m: round2(wa), x_max_m: round2(wa),
        second_min_m: round2(wb), second_max_m: round2(wb), name: null };
      this.boxes.push(b);
      this.draft[this.scanner] = this.boxes;
      this.selected = this.boxes.length - 1;
      this.drag = { i: this.selected, mode: "draw", startA: wa, startB: wb };
    }
    this.renderCanvas();
  }

  onMove(e) {
    if (!this.drag) return;
    const [px, py] = this.canvasXY(e);
    const [wa, wb] = this.toWorld(px, py);
    const d = this.drag;
    const b = this.boxes[d.i];
    if (d.mode === "draw") {
      b.x_min_m = round2(Math.min(d.startA, wa)); b.x_max_m = round2(Math.max(d.startA, wa));
      b.second_min_m = round2(Math.min(d.startB, wb)); b.second_max_m = round2(Math.max(d.startB, wb));
    } else if (d.mode === "move") {
      const da = wa - d.startA, db = wb - d.startB;
      b.x_min_m = round2(d.orig.x_min_m + da); b.x_max_m = round2(d.orig.x_max_m + da);
      b.second_min_m = round2(d.orig.second_min_m + db); b.second_max_m = round2(d.orig.second_max_m + db);
    } else {
      const aKey = d.corner[1] === "0" ? "x_min_m" : "x_max_m";
      const bKey = d.corner[3] === "0" ? "second_min_m" : "second_max_m";
      b[aKey] = round2(wa); b[bKey] = round2(wb);
    }
    this.renderCanvas();
  }

  onUp(e) {
    const d = this.drag;
    if (!d) return;
    this.drag = null;
    const b = this.boxes[d.i];
    // keep boxes ordered after a corner crossed its opposite
    if (b.x_min_m > b.x_max_m) [b.x_min_m, b.x_max_m] = [b.x_max_m, b.x_min_m];
    if (b.second_min_m > b.second_max_m) [b.second_min_m, b.second_max_m] = [b.second_max_m, b.second_min_m];
    if (d.mode === "draw" && (b.x_max_m - b.x_min_m < MIN_SIZE_M || b.second_max_m - b.second_min_m < MIN_SIZE_M)) {
      // A click, not a drag: select the smallest box of this view under it (or none).
      this.boxes.splice(d.i, 1);
      this.selected = this.boxAt(d.startA, d.startB);
      this.render();
      return;
    }
    this.markDirty();
  }
}

function select(options, value, onChange, testid) {
  const s = document.createElement("select");
  for (const o of options) s.add(new Option(o, o));
  s.value = value;
  s.setAttribute("data-testid", testid);
  s.addEventListener("change", () => onChange(s.value));
  return s;
}

function cleanBox(b) {
  const out = { kind: b.kind, frame: b.frame };
  for (const f of FIELDS) out[f] = Number(b[f]);
  if (b.name) out.name = b.name;
  return out;
}

/** {scanner: [box]} from the shapes a boxes answer may take. */
export function normaliseBoxes(data) {
  if (!data || typeof data !== "object") return {};
  if (data.boxes && typeof data.boxes === "object" && !Array.isArray(data.boxes)) return data.boxes;
  if (data.scanners && typeof data.scanners === "object") {
    const out = {};
    for (const [k, v] of Object.entries(data.scanners)) out[k] = Array.isArray(v) ? v : v.boxes || [];
    return out;
  }
  if (data.scanner && Array.isArray(data.boxes)) return { [data.scanner]: data.boxes };
  const out = {};
  for (const [k, v] of Object.entries(data)) if (Array.isArray(v)) out[k] = v;
  return out;
}
