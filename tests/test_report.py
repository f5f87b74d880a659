"""robolearn.report: inline Markdown renders in the HTML, and check_report's text checks."""

from __future__ import annotations

import pytest

from robolearn import report as rp


@pytest.mark.parametrize(("text", "html"), [
    ("_model_learning: 6.4 s_", "<em>model_learning: 6.4 s</em>"),
    ("a *b* c", "a <em>b</em> c"),
    ("**x** and `a_b_c`", "<strong>x</strong> and <code>a_b_c</code>"),
    ("mu_0 = 0, sigma_0 = 10", "mu_0 = 0, sigma_0 = 10"),  # underscores inside words stay
    ("against V* from value iteration", "against V* from value iteration"),
    ("tr Cov / ||grad R||^2 < 1", "tr Cov / ||grad R||^2 &lt; 1"),
])
def test_inline_markdown(text, html):
    assert rp._inline(text) == html


def _problems(*blocks):
    return rp.text_problems(rp.to_html(list(blocks), "t"))


def test_a_clean_page_has_no_problems():
    assert _problems(rp.paragraph("_Wall time of x: 1.0 s._"), rp.paragraph("**A title**"),
                     rp.paragraph("One sentence. Another one, with `code_here`."),
                     rp.table(["a", "b"], [["-3 (9 of 10 trials)", 1.5]])) == []


@pytest.mark.parametrize(("block", "why"), [
    (rp.paragraph("Literal **bold that never closes."), "Markdown marker"),
    (rp.paragraph("m1 = -0.07297 kg is negative (physically implausible)"), "full stop"),
    (rp.paragraph("The fit is long enough to count as one. The fit is long enough to count as one."),
     "repeats the sentence"),
    (rp.table(["a"], [[float("nan")]]), "table cell"),
    (rp.table(["a"], [["-1 [nan, nan]"]]), "table cell"),
])
def test_text_problems_are_found(block, why):
    problems = _problems(block)
    assert len(problems) == 1 and why in problems[0], problems


def test_check_report_reads_the_html(tmp_path):
    (tmp_path / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    blocks = [rp.paragraph("Fine."), rp.figure(tmp_path / "fig.png", "A caption without a stop"),
              rp.table(["x"], [[float("nan")]])]
    rp.write_report(blocks, tmp_path, "t")
    (tmp_path / "results.json").write_text("{}")
    problems = rp.check_report(tmp_path)
    assert any("full stop" in p for p in problems) and any("table cell" in p for p in problems)


def test_report_md_shows_each_caption_once(tmp_path):
    """Issue 30: report.md showed every caption twice, as the alt text and in italics."""
    (tmp_path / "policy_search_course_fig6.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    caption = "Subtracting the mean return: final mean return -1787 after 100 iterations."
    md, page = rp.write_report([rp.figure(tmp_path / "policy_search_course_fig6.png", caption)],
                               tmp_path, "t")
    text = md.read_text()
    assert text.count(caption) == 1
    assert "![policy search course fig6](policy_search_course_fig6.png)" in text
    html_text = page.read_text()
    assert html_text.count("final mean return -1787") == 1 and "alt='policy search course fig6'" in html_text


def test_a_sentence_shared_by_two_captions_is_a_problem(tmp_path):
    """Issue 30: one caption phrase appeared 4 times, another 5 times."""
    for name in ("a", "b"):
        (tmp_path / f"{name}.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    shared = "Profile physical, 2 trials x 30 iterations x 25 episodes."
    blocks = [rp.figure(tmp_path / "a.png", f"Figure 6: the mean baseline ends at -1.8e3. {shared}"),
              rp.figure(tmp_path / "b.png", f"Figure 7: alpha 0.4 ends at -56 here. {shared}")]
    problems = _problems(*blocks)
    assert len(problems) == 1 and "in 2 captions" in problems[0] and "Profile physical" in problems[0]
    blocks[1] = rp.figure(tmp_path / "b.png", "Figure 7: alpha 0.4 ends at -56 here.")
    assert _problems(*blocks) == []
