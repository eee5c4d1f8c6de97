// The six motions, in the JSON telegram's frames (README "Frames, units and time" and the
// telegram table): display unit, scale from lru.state, and the sign convention an operator
// sees on hover, with how the other telegrams differ.

export const AXES = [
  {
    id: "x", key: "x", field: "x", name: "surge", unit: "cm", scale: 100, digits: 1, minSpan: 2,
    sign: "Surge: + toward the target (B's +x, \"bow\"). Position of the LRU's origin in the level frame L relative to the reference, cm.",
  },
  {
    id: "y", key: "y", field: "y", name: "sway", unit: "cm", scale: 100, digits: 1, minSpan: 2,
    sign: "Sway: + to port (B's +y, left). Relative to the reference, cm.",
  },
  {
    id: "z", key: "z", field: "z", name: "heave", unit: "cm", scale: 100, digits: 1, minSpan: 2,
    sign: "Heave: + up (against gravity). TSS1 heave is + up too; $PSXN,23 heave is + down.",
  },
  {
    id: "roll", key: "roll", field: "roll_deg", name: "roll", unit: "°", scale: 1, digits: 2, minSpan: 0.2,
    sign: "Roll: + port side up (ZYX Euler, relative to the horizon). Same sign in TSS1 and $PSXN,23.",
  },
  {
    id: "pitch", key: "pitch", field: "pitch_deg", name: "pitch", unit: "°", scale: 1, digits: 2, minSpan: 0.2,
    sign: "Pitch: + bow (toward the target) DOWN (ZYX Euler). TSS1 and $PSXN,23 pitch are + bow up, the opposite sign.",
  },
  {
    id: "yaw", key: "yaw", field: "yaw_deg", name: "yaw", unit: "°", scale: 1, digits: 2, minSpan: 0.2,
    sign: "Yaw: + counter-clockwise seen from above, heading change since the reference. $PSXN,23 heading is clockwise (= −yaw mod 360).",
  },
];

/** "+12.3" style text with a fixed sign column; "—" when not a finite number. */
export function formatSigned(v, digits) {
  if (typeof v !== "number" || !Number.isFinite(v)) return "—";
  const s = Math.abs(v).toFixed(digits);
  const zero = Number(s) === 0;
  return (v < 0 && !zero ? "−" : "+") + s;
}
