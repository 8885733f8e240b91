"""Every number a protocol file gives as a thesis's setting is in the thesis's text where the file cites it.

For each ``thesis_settings`` entry of ``protocols/*.yaml`` whose value holds a number (a number, a list
of them, or a number in words such as "455 x 256"), some line the cite names (``l. 89``, ``l. 720-722``,
``l. 76, 94``), give or take :data:`SLACK` lines, holds that number in one of its textual forms
(:func:`numbers_in`: 9,418 for 9418, 3.16e-3 or 0.00316, 70 % for 0.7). A value the thesis gives by
arithmetic (231 of 334 frames: 0.6916) passes where the cite writes the arithmetic ("231 / 334") and each
of its numbers is in the cited lines. 0 and 1 are the settings' "none" and "unweighted" (no warm-up, no
crop, every element alike), which a thesis states in words; they are not looked up. A phrase the cite
quotes ('...' or "...") must be in the cited lines too.
"""

from __future__ import annotations

import ast
import math
import operator
import re

import pytest
import yaml
from conftest import ROOT

SEEDS = next((p for p in (ROOT / "shared" / "seeds", ROOT.parent / "shared" / "seeds") if p.is_dir()), None)
SLACK = 3  # lines either side of a cited line
WORDS = {0.0, 1.0}  # "none" and "unweighted": stated in words, not as a number
# values a thesis states in words that need a number from outside its text, each with the reason
OUTSIDE = {
    ("spaceynet", "models.*.base_width"): (32.0, "l. 1440's 'less than half' of U-Net's widths: U-Net's 64 "
                                                  "(Ronneberger et al.) halved, models/spaceynet.py"),
}

# a number as a thesis writes it: 9,418 | 0.00316 | 3.16e-3 | 1e-3 | .5; then an optional percent sign
NUMBER = re.compile(r"(?<![\w.])(\d{1,3}(?:,\d{3})+|\d+(?:\.\d+)?|\.\d+)(?:[eE]([-+−]?\d+))?(?![\w.]*\d)\s?(%)?")
TIMES = re.compile(r"(?<=\d)\s?[x×]\s?(?=\d)")  # 455x256, 5×5: two numbers
POWER = re.compile(r"10\s?\^\s?\{?([-−]?\d+)\}?")  # 10^-3, 10^{-3}
LINES = re.compile(r"\bl\. (\d+(?:[-–]\d+)?(?:, \d+(?:[-–]\d+)?)*)")
QUOTE = re.compile(r"(?<!\w)'([^']{4,}?)'(?!\w)|\"([^\"]{4,})\"")  # 'words', not Table 4.1's
ARITHMETIC = re.compile(r"[\d.,]+(?:\s*[-+*/x×]\s*\(?\s*[\d.,]+\s*\)?)+")


def numbers_in(text: str) -> set[float]:
    """Every number ``text`` writes, each in the forms it stands for: ``9,418`` is 9418, ``3.16e-3`` and
    ``10^-3`` are what they say, ``70 %`` is 70 and 0.7. Digits inside a word (``Fig 2-2``'s 2 is a number,
    ``GoogLeNet5`` is not) and version-like runs (``2.0.1``) are not numbers."""
    out: set[float] = set()
    text = TIMES.sub(" x ", text)
    for m in NUMBER.finditer(text):
        value = float(m[1].replace(",", "") + (f"e{m[2].replace('−', '-')}" if m[2] else ""))
        out.add(value)
        if m[3]:
            out.add(value / 100)
    for m in POWER.finditer(text):
        out.add(10.0 ** int(m[1].replace("−", "-")))
    return out


def value_numbers(value) -> list[float]:
    """The numbers a thesis_settings value holds: numbers, lists of them, numbers written in a string."""
    if isinstance(value, bool) or value is None:
        return []
    if isinstance(value, (int, float)):
        return [float(value)]
    if isinstance(value, (list, tuple)):
        return [x for v in value for x in value_numbers(v)]
    if isinstance(value, dict):
        return [x for v in value.values() for x in value_numbers(v)]
    return sorted(numbers_in(str(value)))


def precision(x: float) -> float:
    """Half the last digit ``x`` is written to (0.6916: 5e-5; 2.92e-06: 5e-9): how near arithmetic must come."""
    text = repr(x)
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.partition(".")[2].rstrip("0")) if "." in mantissa else 0
    return 0.5 * 10.0 ** (-decimals + (int(exponent) if exponent else 0))


OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def evaluate(expression: str) -> tuple[float, list[float]] | None:
    """The value of ``expression`` (numbers, + - * / x and parentheses) and the numbers it uses; None if it is
    not arithmetic."""
    source = expression.replace(",", "").replace("×", "*").replace("x", "*")
    try:
        tree = ast.parse(source, mode="eval").body
    except SyntaxError:
        return None
    used: list[float] = []

    def walk(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            used.append(float(node.value))
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in OPS:
            return OPS[type(node.op)](walk(node.left), walk(node.right))
        raise ValueError(node)

    try:
        return walk(tree), used
    except (ValueError, ZeroDivisionError):
        return None


def cited_lines(cite: str) -> list[int]:
    """The line numbers a cite names: ``l. 89``, ``l. 1416-1428``, ``l. 76, 94`` (ranges in full)."""
    out = []
    for m in LINES.finditer(cite):
        for part in m[1].split(", "):
            first, _, last = part.replace("–", "-").partition("-")
            out += range(int(first), int(last or first) + 1)
    return out


def window(lines: list[str], cited: list[int]) -> str:
    keep = sorted({i for n in cited for i in range(max(n - SLACK, 1), min(n + SLACK, len(lines)) + 1)})
    return "\n".join(lines[i - 1] for i in keep)


def unfound(value, cite: str, text: str) -> list[float]:
    """The numbers of ``value`` that ``text`` (the cited lines) does not hold, directly or by the cite's arithmetic."""
    found = numbers_in(text)
    derived = [r for m in ARITHMETIC.finditer(cite) if (r := evaluate(m[0]))
               and all(any(math.isclose(u, f, rel_tol=1e-9) for f in found) for u in r[1])]
    missing = []
    for x in value_numbers(value):
        if x in WORDS or any(math.isclose(x, f, rel_tol=1e-9) for f in found):
            continue
        if any(abs(x - result) <= precision(x) for result, _ in derived):
            continue
        missing.append(x)
    return missing


def _entries():
    for path in sorted((ROOT / "protocols").glob("*.yaml")):
        data = yaml.safe_load(path.read_text())
        for key, entry in data["thesis_settings"].items():
            yield pytest.param(data["thesis"], key, entry, OUTSIDE.get((path.stem, key)), id=f"{path.stem}:{key}")


def _thesis(name: str) -> list[str]:
    if SEEDS is None:
        pytest.skip("the theses' texts (shared/seeds/) are not beside this checkout")
    return (SEEDS / name).read_text(encoding="utf-8").splitlines()


@pytest.mark.parametrize("thesis, key, entry, outside", list(_entries()))
def test_each_cited_line_holds_the_settings_number(thesis, key, entry, outside):
    lines = _thesis(thesis)
    cited = cited_lines(str(entry["cite"]))
    assert cited, f"{key}: the cite names no line (l. N): {entry['cite']!r}"
    assert max(cited) <= len(lines), f"{key}: the cite names l. {max(cited)}, past the text's {len(lines)} lines"
    text = window(lines, cited)
    missing = [x for x in unfound(entry["value"], str(entry["cite"]), text) if not outside or x != outside[0]]
    assert not missing, f"{key}: {missing} not within {SLACK} lines of l. {cited} ({entry['cite']})"
    for m in QUOTE.finditer(str(entry["cite"])):
        quoted = m[1] or m[2]
        assert " ".join(quoted.split()) in " ".join(text.split()), f"{key}: {quoted!r} is not in l. {cited}"


def test_the_theses_are_where_the_protocols_say():
    for path in (ROOT / "protocols").glob("*.yaml"):
        assert _thesis(yaml.safe_load(path.read_text())["thesis"]), path


def test_numbers_in_reads_the_forms_a_thesis_writes():
    assert numbers_in("9,418 images") == {9418.0}
    assert numbers_in("a rate of 0.00316") == {0.00316}
    assert numbers_in("3.16e-3") == {0.00316}
    assert numbers_in("lr 1e-3") == {0.001}
    assert numbers_in("lr 10^-3 and 10^{-4}") >= {0.001, 0.0001}
    assert numbers_in("70% of the images") == {70.0, 0.7}
    assert numbers_in("70 % / 30 %") == {70.0, 0.7, 30.0, 0.3}
    assert numbers_in("455x256 px, a 5×5 filter") == {455.0, 256.0, 5.0}
    assert numbers_in("Table 3.2: 231 training") == {3.2, 231.0}
    # strict: a digit inside a word, a version and a thousands group that is not one are no numbers
    assert numbers_in("GoogLeNet5, Keras 2.0.1") == set()
    assert 9418.0 not in numbers_in("94,18") and 9.0 not in numbers_in("9418")
    assert 0.7 not in numbers_in("70 images")


def test_value_numbers_and_precision():
    assert value_numbers([[1, None], [2, None], [None, 10]]) == [1.0, 2.0, 10.0]
    assert value_numbers("Shop Facade (455 x 256 colour)") == [256.0, 455.0]
    assert value_numbers(True) == [] and value_numbers("none") == []
    assert precision(0.6916) == pytest.approx(5e-5) and precision(2.92e-06) == pytest.approx(5e-9)
    assert precision(450) == 0.5


def test_arithmetic_in_a_cite_derives_a_value_from_the_texts_numbers():
    text = "small NORB 648 324 96x96\nShop Facade 231 103 455x256"
    assert unfound(0.6916, "Table 3.2 (l. 329): 231 / 334", text + "\n334") == []
    assert unfound(0.6916, "Table 3.2 (l. 329): 231 / 334", text) == [0.6916]  # 334 is not in the lines
    assert unfound(0.6667, "648 / (648 + 324)", text) == []
    assert unfound(0.6667, "648 / (648 + 324)", text.replace("324", "325")) == [0.6667]
    assert unfound(0.6917, "231 / 334", text + " 334") == [0.6917]  # 0.69162 to four places is 0.6916
    assert unfound(455, "", text) == [] and unfound(456, "", text) == [456.0]
    assert unfound([0.0, 1.0], "", "") == []  # none and unweighted, stated in words
    assert evaluate("250 + 100 + 100") == (450.0, [250.0, 100.0, 100.0]) and evaluate("a / b") is None


def test_cited_lines_reads_lists_and_ranges():
    assert cited_lines("§2.1 (l. 89): 6592 + 2826, §3 (l. 215)") == [89, 215]
    assert cited_lines("Table A.1 (l. 720-722)") == [720, 721, 722]
    assert cited_lines("§2.1, Fig 2-2 (l. 76, 94)") == [76, 94]
    assert cited_lines("Table 3.3") == []


def test_a_quote_is_a_phrase_not_a_possessive():
    cite = "Table 4.1's phantom, l. 524: 'in grayscale', U-Net's 64"
    assert [m[1] or m[2] for m in QUOTE.finditer(cite)] == ["in grayscale"]


def test_each_value_from_outside_the_text_is_still_needed():
    """OUTSIDE lists only values that the cited lines indeed lack (a stale entry would hide a wrong cite)."""
    for (stem, key), (value, why) in OUTSIDE.items():
        data = yaml.safe_load((ROOT / "protocols" / f"{stem}.yaml").read_text())
        entry = data["thesis_settings"][key]
        text = window(_thesis(data["thesis"]), cited_lines(entry["cite"]))
        assert unfound(entry["value"], entry["cite"], text) == [value], (stem, key, why)
