// "Goal reached? Confirm / Not yet": the goal detector's proposal on a real robot (and in the
// operator success mode). The robot stands still while it waits; the answer goes over REST
// (POST /api/episodes/{id}/goal, with the token), so it works while the socket is down.

import { control } from "./api.js";
import { h, toast } from "./util.js";

export function goalBanner(episodeId) {
  const text = h("span", { class: "grow", id: "goal-text" }, "");
  const confirm = h("button", { class: "good", type: "button", id: "goal-confirm" }, "Confirm");
  const notYet = h("button", { type: "button", id: "goal-not-yet" }, "Not yet");
  const element = h("div", { class: "banner warn hidden", id: "goal-banner", role: "alertdialog" },
    h("strong", {}, "Goal reached? "), text, " ", confirm, " ", notYet);

  function show(proposal) {
    if (!proposal) {
      element.className = "banner warn hidden";
      return;
    }
    const where = proposal.distance_m == null ? "" : ` ${proposal.distance_m.toFixed(2)} m`;
    text.textContent = `The detector sees the toy${where} ahead (step ${proposal.step}, ${proposal.source}). The robot is standing still.`;
    element.className = "banner warn";
  }

  async function answer(reached) {
    for (const b of [confirm, notYet]) b.disabled = true;
    try {
      await control(episodeId, "goal", { reached });
      show(null);
      toast(reached ? "goal confirmed" : "carrying on", "ok");
    } catch (err) {
      toast(`goal answer failed: ${err.message}`, "bad");
    } finally {
      for (const b of [confirm, notYet]) b.disabled = false;
    }
  }
  confirm.addEventListener("click", () => answer(true));
  notYet.addEventListener("click", () => answer(false));

  function onEvent(evt) {
    if (evt.type === "goal_proposal") show(evt);
    else if (evt.type === "goal_answer" || evt.type === "decision" || evt.type === "episode_state") show(null);
  }
  return { element, onEvent, show };
}
