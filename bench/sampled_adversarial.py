"""Spec §9.2's measurement: the sampled law against joint-targeted adversaries (writes bench/results)."""

import json
import pathlib
import sys

from pinrobust.studies.adversarial import adversarial_markdown, joint_targeted_study

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "bench/results")
out.mkdir(parents=True, exist_ok=True)
rows = joint_targeted_study()
(out / "sampled_adversarial.md").write_text(adversarial_markdown(rows))
(out / "sampled_adversarial.json").write_text(json.dumps([r.as_dict() for r in rows], indent=1))
print(adversarial_markdown(rows))
