// Login for write actions. Without it the page is read-only, says so, and every write
// control (class "write", data-role = the role it needs) is disabled with the reason in
// its tooltip and in a visible hint.

import { get, post } from "./api.js";

const RANK = { viewer: 1, operator: 2, control: 3 };

export class Auth {
  constructor({ log }) {
    this.log = log;
    this.role = null;
    this.name = null;
    this.listeners = [];
    this.reasons = {};
    this.el = {
      state: document.getElementById("login-state"),
      form: document.getElementById("login-form"),
      token: document.getElementById("login-token"),
      logout: document.getElementById("logout"),
      error: document.getElementById("login-error"),
    };
    this.el.form.addEventListener("submit", (e) => { e.preventDefault(); this.login(this.el.token.value.trim()); });
    this.el.logout.addEventListener("click", () => this.logout());
  }

  can(role) { return this.role !== null && (RANK[this.role] || 0) >= RANK[role]; }

  onChange(fn) { this.listeners.push(fn); }

  /** Ask the backend who this browser is (the login cookie survives a reload). */
  async refresh() {
    try {
      const me = await get("/auth/me");
      this.set(me && me.role ? me.role : null, me && me.name);
    } catch (e) {
      if (e.status === 0) return; // no connection: keep what we know
      if (e.status === 401) {
        // An expired login cookie makes every request 401: drop it (HttpOnly: the server must).
        try { await post("/auth/logout"); } catch (e2) { /* nothing more to do */ }
        this.log.local("login", `${e.message}`, "warning");
        this.el.error.textContent = e.message;
      }
      this.set(null, null);
    }
  }

  async login(token) {
    this.el.error.textContent = "";
    if (!token) { this.el.error.textContent = "enter a token"; return; }
    try {
      const res = await post("/auth/login", { token });
      this.el.token.value = "";
      this.set(res.role || "operator", res.name || null);
      this.log.local("login", `logged in as ${this.name || "?"} (${this.role})`);
    } catch (e) {
      this.el.error.textContent = e.message;
    }
  }

  async logout() {
    try { await post("/auth/logout"); } catch (e) { /* the cookie is dropped anyway */ }
    this.set(null, null);
    this.log.local("login", "logged out");
  }

  set(role, name) {
    this.role = role;
    this.name = name;
    const st = this.el.state;
    if (role) {
      st.textContent = `${name || "logged in"} · ${role}`;
      st.title = `logged in as ${name || "?"} with role ${role}`;
      st.dataset.role = role;
    } else {
      st.textContent = "read-only";
      st.title = "Read-only: log in with an operator token to change boxes, recordings or replay";
      delete st.dataset.role;
    }
    this.el.form.hidden = !!role;
    this.el.logout.hidden = !role;
    this.applyToControls();
    for (const fn of this.listeners) fn(role);
  }

  /** Enable write controls the role allows; others are disabled with the reason. */
  /** A state reason a control is disabled for, e.g. "no recording is running"; "" clears. */
  setReason(id, why) {
    if ((this.reasons[id] || "") === (why || "")) return;
    this.reasons[id] = why || "";
    this.applyToControls();
  }

  applyToControls() {
    const extraReasons = this.reasons;
    for (const el of document.querySelectorAll(".write")) {
      const need = el.dataset.role || "operator";
      let why = "";
      if (!this.role) why = `read-only: log in as ${need} to use this`;
      else if (!this.can(need)) why = `your role (${this.role}) may not do this: needs ${need}`;
      else if (extraReasons[el.id]) why = extraReasons[el.id];
      el.disabled = !!why;
      el.title = why || el.dataset.help || "";
      el.setAttribute("aria-description", why);
    }
  }
}
