#!/usr/bin/env python3
"""Writes the hostile-input corpus of swinglab and its manifest.

Deterministic (fixed seeds, no clock): running it again gives the same bytes.
Usage: python3 test/hostile/generate.py   (writes next to this script)

Each file gets one manifest entry (manifest.json) saying what an upload of it
must give, read by test/server/hostile_upload_test.cpp and
test/cli/hostile_cli_test.cpp:
  expect   "refuse": a 4xx problem document with a status in `status`;
           "accept": 201 (the input is valid), with `samples` and `channels`;
           "either": valid but extreme input; 201 (then `samples`/`channels`
           hold when given) or a refusal with a status in `status`.
  line     when a 422 names where the file is wrong: the exact 1-based line,
           "any" (a line must be named), or null (no location applies).
  column   [lo, hi]: the reported column must lie in this range (a field index
           for delimited text, a character for JSON), "any", or null.
  content_type  sent with the raw upload and in the multipart part; it also
           picks the CLI's --format (see the tests).
The big inputs (10 MB line, a million columns, 30 MB of [[],[],...]) are
built by the tests at run time; they are not files here.
"""

import json
import math
import os
import random
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
FOLDERS = ("delimited", "json", "nmea", "binary")
MAX_FILE_BYTES = 256 * 1024

CONTENT_TYPES = {
    ".csv": "text/csv",
    ".tsv": "text/tab-separated-values",
    ".txt": "text/plain",
    ".json": "application/json",
    ".nmea": "application/x-nmea",
    ".bin": "application/octet-stream",
}

entries = []
written = {}

BASE_CHANNELS = ["t", "mx", "my"]
N = 24  # samples in the base logs: enough for the fit, small enough to read


def add(name, data, expect, family, status=None, line=None, column=None, samples=None,
        channels=None, content_type=None, note=""):
    if isinstance(data, str):
        data = data.encode("utf-8")
    assert name not in written, name
    assert expect in ("refuse", "accept", "either"), expect
    assert len(data) < MAX_FILE_BYTES, (name, len(data))
    if expect == "accept":
        assert samples is not None and channels is not None, name
        assert status is None, name
    else:
        status = status or [422]
    if isinstance(column, int):
        column = [column, column]
    for other, other_data in written.items():
        # Identical bytes would be a duplicate upload (200), not a new case.
        assert other_data != data, (name, other)
    written[name] = data
    ext = os.path.splitext(name)[1]
    entries.append({
        "file": name,
        "family": family,
        "expect": expect,
        "status": status,
        "line": line,
        "column": column,
        "samples": samples,
        "channels": sorted(channels) if channels else None,
        "content_type": content_type or CONTENT_TYPES[ext],
        "note": note,
    })


def where(text, marker, occurrence=1):
    """1-based line and [first, last + 1] character columns of marker in text."""
    pos = -1
    for _ in range(occurrence):
        pos = text.index(marker, pos + 1)
    line = text.count("\n", 0, pos) + 1
    start = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, [start, start + len(marker)]


# ---------------------------------------------------------------- base logs

def circle(i, n=N):
    a = 2.0 * math.pi * i / n
    return 100.0 + 50.0 * math.cos(a), -20.0 + 40.0 * math.sin(a)


def rows(n=N, sep=",", t_scale=1.0):
    out = []
    for i in range(n):
        mx, my = circle(i, n)
        out.append(f"{i * 0.5 * t_scale:g}{sep}{mx:.3f}{sep}{my:.3f}")
    return out


def csv(header="t,mx,my", body=None, end="\n", sep=","):
    body = rows(sep=sep) if body is None else body
    return end.join([header] + body) + end


BASE_CSV = csv()
# Line numbers in BASE_CSV: header is line 1, sample i is line i + 2.


def replace_cell(text, line, column, value, sep=","):
    lines = text.split("\n")
    cells = lines[line - 1].split(sep)
    cells[column - 1] = value
    lines[line - 1] = sep.join(cells)
    return "\n".join(lines)


def delimited():
    fam = "empty"
    add("delimited/empty.csv", b"", "refuse", fam, status=[400, 422],
        note="zero bytes: nothing was uploaded")
    add("delimited/one_space.csv", " ", "refuse", fam)
    add("delimited/one_newline.csv", "\n", "refuse", fam)
    add("delimited/crlf_blank_lines.csv", "\r\n" * 50, "refuse", fam)
    add("delimited/tabs_and_blanks.csv", "\t \t\n  \n\t\n", "refuse", fam)
    add("delimited/comments_only.csv", "# a\n// b\n#\n", "refuse", fam)
    add("delimited/bom_only.csv", b"\xef\xbb\xbf", "refuse", fam)
    add("delimited/bom_newline.csv", b"\xef\xbb\xbf\n\n", "refuse", fam)

    fam = "header_only"
    add("delimited/header_only.csv", "t,mx,my", "refuse", fam, line=1)
    add("delimited/header_only_lf.csv", "t,mx,my\n", "refuse", fam, line=1)
    add("delimited/header_only_crlf.csv", "t,mx,my\r\n", "refuse", fam, line=1)
    add("delimited/header_then_comments.csv", "t,mx,my\n# no data\n\n// none\n", "refuse", fam, line=1)
    add("delimited/header_only_after_comments.csv", "# swing\n\nt,mx,my\n", "refuse", fam, line=3)
    add("delimited/header_only.tsv", "t\tmx\tmy\n", "refuse", fam, line=1)
    add("delimited/header_only_whitespace.txt", "  t  mx  my  \n", "refuse", fam, line=1)

    fam = "too_few_samples"
    for n in range(1, 5):
        add(f"delimited/too_few_{n}.csv", csv(body=rows(N)[:n]), "refuse", fam)

    fam = "truncated"
    add("delimited/trunc_mid_header.csv", "t,mx,m", "refuse", fam, line=1,
        note="my is missing from the cut header")
    cut = BASE_CSV.rstrip("\n").split("\n")
    last = len(cut)
    mx, my = circle(N - 1)
    t = (N - 1) * 0.5
    add("delimited/trunc_row_one_field.csv", "\n".join(cut[:-1] + [f"{t:g}"]),
        "refuse", fam, line=last, column=2)
    add("delimited/trunc_row_two_fields.csv", "\n".join(cut[:-1] + [f"{t:g},{mx:.3f}"]),
        "refuse", fam, line=last, column=3)
    add("delimited/trunc_row_trailing_comma.csv", "\n".join(cut[:-1] + [f"{t:g},{mx:.3f},"]),
        "refuse", fam, line=last, column=3)
    add("delimited/trunc_mid_exponent.csv", "\n".join(cut[:-1] + [f"{t:g},{mx:.3f},1e"]),
        "refuse", fam, line=last, column=3)
    add("delimited/trunc_mid_sign.csv", "\n".join(cut[:-1] + [f"{t:g},{mx:.3f},-"]),
        "refuse", fam, line=last, column=3)
    add("delimited/trunc_mid_number.csv", "\n".join(cut[:-1] + [f"{t:g},{mx:.3f},-1"]),
        "accept", fam, samples=N, channels=BASE_CHANNELS,
        note="cut inside the last number: still a number, so valid")
    add("delimited/trunc_open_quote.csv", "\n".join(cut[:-1] + [f'{t:g},{mx:.3f},"-1']),
        "either", fam, line=last, column=3, samples=N, channels=BASE_CHANNELS)
    add("delimited/trunc_no_final_newline.csv", BASE_CSV.rstrip("\n"), "accept", fam,
        samples=N, channels=BASE_CHANNELS)

    fam = "huge_numbers"
    line = 7
    for name, value, expect in [
        ("mx_1e400", "1e400", "refuse"),
        ("mx_minus_1e400", "-1e400", "refuse"),
        ("mx_1e99999", "1e99999", "refuse"),
        ("mx_just_above_max", "1.797693134862316e308", "refuse"),
        ("mx_400_digits", "1" + "0" * 400, "refuse"),
        ("mx_1e308", "1e308", "either"),
        ("mx_minus_1e308", "-1e308", "either"),
        ("mx_double_max", "1.7976931348623157e308", "either"),
        ("mx_1e-320", "1e-320", "either"),
        ("mx_1e-400", "1e-400", "either"),
        ("mx_4000_zero_digits", "0." + "0" * 4000 + "1", "either"),
        ("mx_1e22", "1e22", "accept"),
        ("mx_2_pow_64", "18446744073709551616", "accept"),
        ("mx_leading_zeros", "0" * 3000 + "105", "accept"),
    ]:
        text = replace_cell(BASE_CSV, line, 2, value)
        if expect == "accept":
            add(f"delimited/{name}.csv", text, expect, fam, samples=N, channels=BASE_CHANNELS)
        else:
            add(f"delimited/{name}.csv", text, expect, fam, line=line, column=2,
                samples=N, channels=BASE_CHANNELS)
    add("delimited/t_1e400.csv", replace_cell(BASE_CSV, N + 1, 1, "1e400"), "refuse", fam,
        line=N + 1, column=1)
    add("delimited/my_minus_1e400_last_row.csv", replace_cell(BASE_CSV, N + 1, 3, "-1e400"),
        "refuse", fam, line=N + 1, column=3)
    all_big = csv(body=[f"{i},1e308,-1e308" for i in range(N)])
    add("delimited/all_1e308.csv", all_big, "either", fam, samples=N, channels=BASE_CHANNELS)
    # Non-finite only after the unit conversion: rad -> deg multiplies by 57.3.
    body = [r + f",{(i * 0.26):.2f}" for i, r in enumerate(rows())]
    text = csv(header="t,mx,my,heading_rad", body=body)
    add("delimited/heading_rad_1e308.csv", replace_cell(text, 9, 4, "1e308"), "refuse", fam,
        line=9, column=4, note="1e308 rad is 5.7e309 degrees: not a finite double")
    body = [r + ",0.01" for r in rows()]
    text = csv(header="t,mx,my,pitch_rad", body=body)
    add("delimited/pitch_rad_1e307.csv", replace_cell(text, 4, 4, "1e307"), "refuse", fam,
        line=4, column=4)
    add("delimited/pitch_rad_3e306.csv", replace_cell(text, 4, 4, "3e306"), "either", fam,
        samples=N, channels=BASE_CHANNELS + ["pitch"], note="3e306 rad is 1.7e308 degrees: still finite")
    # A sample rate of 1e-320 Hz makes t = index / rate infinite.
    no_t = [r.split(",", 1)[1] for r in rows()]
    add("delimited/rate_1e-320.csv", "Fs,1e-320\nmx,my\n" + "\n".join(no_t) + "\n", "refuse", fam,
        line="any", note="t = index / 1e-320 is infinite from the second sample")
    add("delimited/rate_1e308.csv", "Fs,1e308\nmx,my\n" + "\n".join(no_t) + "\n", "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/rate_zero.csv", "Fs,0\nmx,my\n" + "\n".join(no_t) + "\n", "accept", fam,
        samples=N, channels=["mx", "my"], note="a zero rate gives no time channel")
    add("delimited/rate_nan.csv", "Fs,nan\nmx,my\n" + "\n".join(no_t) + "\n", "either", fam,
        samples=N, channels=["mx", "my"])
    add("delimited/rate_minus_1e400.csv", "Fs,-1e400\nmx,my\n" + "\n".join(no_t) + "\n", "either", fam,
        samples=N, channels=["mx", "my"])
    add("delimited/time_ms_1e-320.csv",
        csv(header="time_ms,mx,my", body=[f"{i}e-320,{r.split(',', 1)[1]}" for i, r in enumerate(rows())]),
        "either", fam, samples=N, channels=BASE_CHANNELS,
        note="1e-320 ms is 1e-323 s: finite, subnormal")

    fam = "nan_inf"
    for i, value in enumerate(["nan", "NaN", "NAN", "-nan", "+nan", "nan(0x1)", "inf", "-inf",
                               "+inf", "INF", "Infinity", "-Infinity", "infinity", "1.#INF",
                               "1.#QNAN", "-1.#IND", "#N/A", "NA", "null", "None"]):
        line = 3 + i
        safe = value.replace("#", "hash").replace("/", "_").replace("(", "_").replace(")", "")
        safe = safe.replace("+", "plus_").replace("-", "minus_").replace(".", "_")
        add(f"delimited/mx_{safe}.csv", replace_cell(BASE_CSV, line, 2, value), "refuse", fam,
            line=line, column=2)
    add("delimited/t_nan.csv", replace_cell(BASE_CSV, 5, 1, "nan"), "refuse", fam, line=5, column=1)
    add("delimited/my_inf.tsv", replace_cell(csv(header="t\tmx\tmy", sep="\t", body=rows(sep="\t")),
                                              6, 3, "inf", sep="\t"),
        "refuse", fam, line=6, column=3)
    body = [r + (",nan" if i % 2 else ",inf") for i, r in enumerate(rows())]
    add("delimited/nan_in_unused_column.csv", csv(header="t,mx,my,temperature", body=body),
        "accept", fam, samples=N, channels=BASE_CHANNELS, note="the column is not used")

    fam = "invalid_utf8"
    seqs = {
        "ff": b"\xff", "fe": b"\xfe", "c0_overlong": b"\xc0\xaf", "e0_overlong": b"\xe0\x80\xaf",
        "surrogate": b"\xed\xa0\x80", "lone_continuation": b"\x80", "f5": b"\xf5\x80\x80\x80",
        "five_byte": b"\xf8\x88\x80\x80\x80", "cut_3byte": b"\xe2\x82", "above_10ffff": b"\xf4\x90\x80\x80",
    }
    base = csv(header="t,mx,my,note", body=[r + ",ok" for r in rows()]).encode()
    for k, (name, bad) in enumerate(seqs.items()):
        line = 3 + k
        lines = base.split(b"\n")
        prefix = lines[line - 1][:-2] + b"o"
        lines[line - 1] = prefix + bad + b"k"
        # An encoding error's column is the character on the line (all ASCII before it).
        add(f"delimited/utf8_{name}_in_text_cell.csv", b"\n".join(lines), "refuse", fam,
            line=line, column=len(prefix) + 1, note="invalid UTF-8 in a column that is not used")
    lines = base.split(b"\n")
    lines[0] = b"t,mx,my,n\xffote"
    add("delimited/utf8_in_header_unused.csv", b"\n".join(lines), "refuse", fam, line=1,
        column=len(b"t,mx,my,n") + 1)
    lines = base.split(b"\n")
    lines[0] = b"t,mx\xc3,my,note"
    add("delimited/utf8_in_header_used.csv", b"\n".join(lines), "refuse", fam, line=1, column="any")
    lines = base.split(b"\n")
    first_field = lines[5].split(b",", 1)[0]
    lines[5] = lines[5].replace(b",", b"\xff,", 1)
    add("delimited/utf8_in_number_cell.csv", b"\n".join(lines), "refuse", fam, line=6,
        column=len(first_field) + 1)
    add("delimited/utf8_in_comment.csv", b"# device: HMR\xff3000\n" + BASE_CSV.encode(), "refuse", fam,
        line=1)
    add("delimited/utf8_in_unit_comment.csv", b"# unit: \xc0\xafT\n" + BASE_CSV.encode(), "refuse", fam,
        line=1)
    add("delimited/utf8_in_unit_header.csv", BASE_CSV.replace("mx,my", "mx [u\x00T],my", 1)
        .encode().replace(b"\x00", b"\xfe"), "refuse", fam, line=1, column="any")
    add("delimited/utf8_at_end.csv", BASE_CSV.encode() + b"\xe2\x82", "refuse", fam, line=N + 2)
    add("delimited/utf8_valid_text_cell.csv",
        csv(header="t,mx,my,note", body=[r + ",Kompaß° ✓" for r in rows()]), "accept", fam,
        samples=N, channels=BASE_CHANNELS, note="valid UTF-8 text is fine")

    fam = "bom"
    bom = b"\xef\xbb\xbf"
    add("delimited/bom_single.csv", bom + BASE_CSV.encode(), "accept", fam, samples=N,
        channels=BASE_CHANNELS)
    add("delimited/bom_single_crlf.csv", bom + BASE_CSV.replace("\n", "\r\n").encode(), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/bom_double.csv", bom + bom + BASE_CSV.encode(), "either", fam, line=1,
        samples=N, channels=BASE_CHANNELS, note="the t column must not be dropped silently")
    add("delimited/bom_triple.csv", bom * 3 + BASE_CSV.encode(), "either", fam, line=1,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/bom_partial_2.csv", b"\xef\xbb" + BASE_CSV.encode(), "refuse", fam, line=1,
        column=[1, 1], note="a cut BOM is invalid UTF-8 in the first field")
    add("delimited/bom_partial_1.csv", b"\xef" + BASE_CSV.encode(), "refuse", fam, line=1, column=[1, 1])
    add("delimited/bom_then_partial.csv", bom + b"\xef\xbb" + BASE_CSV.encode(), "refuse", fam,
        line=1, column=[1, 1])
    add("delimited/bom_quoted_header.csv", bom + BASE_CSV.replace("t,mx,my", '"t","mx","my"', 1).encode(),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/bom_inside_quotes.csv", b'"' + bom + BASE_CSV.replace("t,mx", 't",mx', 1).encode(),
        "either", fam, line=1, samples=N, channels=BASE_CHANNELS)
    add("delimited/bom_mid_file.csv", BASE_CSV.replace("\n3,", "\n\ufeff3,", 1), "refuse", fam,
        line=8, column=1, note="U+FEFF before a number on line 8")
    add("delimited/bom_before_comment.csv", bom + b"# unit: uT\n" + BASE_CSV.encode(), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    utf16 = BASE_CSV.encode("utf-16-le")
    add("delimited/utf16le_bom.csv", b"\xff\xfe" + utf16, "refuse", fam)
    add("delimited/utf16be_bom.csv", b"\xfe\xff" + BASE_CSV.encode("utf-16-be"), "refuse", fam)
    add("delimited/utf16le_no_bom.csv", utf16, "refuse", fam)
    add("delimited/utf16le_bom_only.csv", b"\xff\xfe", "refuse", fam)
    add("delimited/utf16be_bom_only.csv", b"\xfe\xff", "refuse", fam)
    add("delimited/utf32le_bom.csv", b"\xff\xfe\x00\x00" + BASE_CSV.encode("utf-32-le"), "refuse", fam)
    add("delimited/utf32be_bom.csv", b"\x00\x00\xfe\xff" + BASE_CSV.encode("utf-32-be"), "refuse", fam)
    add("delimited/utf8_bom_then_utf16_bom.csv", bom + b"\xff\xfe" + utf16, "refuse", fam)
    add("delimited/bom.tsv", bom + csv(header="t\tmx\tmy", sep="\t", body=rows(sep="\t")).encode(),
        "accept", fam, samples=N, channels=BASE_CHANNELS)

    fam = "nul"
    add("delimited/nul_only.csv", b"\x00", "refuse", fam)
    add("delimited/nul_1000.csv", b"\x00" * 1000, "refuse", fam)
    add("delimited/nul_first.csv", b"\x00" + BASE_CSV.encode(), "refuse", fam)
    add("delimited/nul_in_header.csv", BASE_CSV.replace("mx", "m\x00x", 1), "refuse", fam)
    add("delimited/nul_in_cell.csv", replace_cell(BASE_CSV, 9, 2, "10\x002"), "refuse", fam)
    add("delimited/nul_after_number.csv", replace_cell(BASE_CSV, 10, 3, "5\x00"), "refuse", fam)
    add("delimited/nul_last.csv", BASE_CSV + "\x00", "refuse", fam)
    add("delimited/nul_after_bom.csv", bom + b"\x00" + BASE_CSV.encode(), "refuse", fam)
    add("delimited/nul_in_comment.csv", "# a\x00b\n" + BASE_CSV, "refuse", fam)

    fam = "mixed_delimiters"
    body = rows()
    semi = [r.replace(",", ";") for r in body]
    add("delimited/comma_header_semicolon_rows.csv", csv(body=semi), "refuse", fam, line=2, column=2)
    add("delimited/tab_header_comma_rows.tsv", csv(header="t\tmx\tmy", body=body), "refuse", fam,
        line=2, column=2)
    add("delimited/semicolon_and_comma_header.csv", csv(header="t;mx,my"), "refuse", fam, line=1)
    add("delimited/one_semicolon_row.csv", "\n".join(BASE_CSV.split("\n")[:10] + [semi[9]] +
                                                    BASE_CSV.split("\n")[11:]),
        "refuse", fam, line=11, column=2)
    add("delimited/decimal_comma_in_comma_file.csv", replace_cell(BASE_CSV, 4, 2, '"1,5"'), "refuse", fam,
        line=4, column=2)
    add("delimited/spaces_and_tabs.txt", "\n".join(["t \t mx \t my"] + [r.replace(",", " \t ") for r in body]) + "\n",
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    dc = [r.replace(",", ";").replace(".", ",") for r in body]
    dc[3] = dc[3].replace(",", ".", 1)
    add("delimited/semicolon_mixed_decimal_marks.csv", "t;mx;my\n" + "\n".join(dc) + "\n", "accept", fam,
        samples=N, channels=BASE_CHANNELS, note="decimal commas and one decimal point: both read")
    add("delimited/pipe_separated.csv", csv(header="t|mx|my", body=[r.replace(",", "|") for r in body]),
        "refuse", fam, line=1)
    add("delimited/tabs_in_comma_file.csv", csv(body=[r.replace(",", ",\t") for r in body]), "accept", fam,
        samples=N, channels=BASE_CHANNELS)

    fam = "time_backwards"
    add("delimited/time_backwards.csv", replace_cell(BASE_CSV, 12, 1, "1"), "refuse", fam, line=12, column=1)
    add("delimited/time_backwards_tiny.csv", replace_cell(BASE_CSV, 12, 1, "4.499999999999"), "refuse", fam,
        line=12, column=1, note="just below the 4.5 of line 11")
    add("delimited/time_backwards_last.csv", replace_cell(BASE_CSV, N + 1, 1, "0"), "refuse", fam,
        line=N + 1, column=1)
    add("delimited/time_backwards_negative.csv", replace_cell(BASE_CSV, 3, 1, "-1e300"), "refuse", fam,
        line=3, column=1)
    body = [r.split(",", 1)[1] for r in rows()]
    body = [f"{1000 - i * 5},{b}" for i, b in enumerate(body)]
    add("delimited/time_ms_descending.csv", csv(header="time_ms,mx,my", body=body), "refuse", fam,
        line=3, column=1)
    add("delimited/time_equal.csv", csv(body=[f"7,{r.split(',', 1)[1]}" for r in rows()]), "accept", fam,
        samples=N, channels=BASE_CHANNELS, note="equal timestamps are accepted")
    add("delimited/time_second_column_backwards.csv",
        csv(header="mx,t,my", body=[f"{r.split(',')[1]},{(N - i):d},{r.split(',')[2]}" for i, r in enumerate(rows())]),
        "refuse", fam, line=3, column=2)

    fam = "duplicate_columns"
    dup = [r + "," + r.split(",")[1] for r in rows()]
    add("delimited/duplicate_mx.csv", csv(header="t,mx,my,mx", body=dup), "refuse", fam, line=1, column=4)
    add("delimited/duplicate_alias.csv", csv(header="t,mx,my,mag_x", body=dup), "refuse", fam, line=1, column=4)
    add("delimited/duplicate_case.csv", csv(header="t,MX,my,mx", body=dup), "refuse", fam, line=1, column=4)
    tt = [r + "," + r.split(",")[0] for r in rows()]
    add("delimited/duplicate_time.csv", csv(header="t,mx,my,time", body=tt), "refuse", fam, line=1, column=4)
    add("delimited/duplicate_unused.csv", csv(header="t,mx,my,note,note", body=[r + ",a,b" for r in rows()]),
        "accept", fam, samples=N, channels=BASE_CHANNELS, note="two unused columns of one name")
    add("delimited/duplicate_quoted.csv", csv(header='"mx","t","my","mx"', body=[
        f"{r.split(',')[1]},{r.split(',')[0]},{r.split(',')[2]},{r.split(',')[1]}" for r in rows()]),
        "refuse", fam, line=1, column=4)

    fam = "ragged"
    add("delimited/ragged_extra_field.csv", replace_cell(BASE_CSV, 6, 3, "1,2"), "refuse", fam, line=6, column=4)
    add("delimited/ragged_missing_field.csv", "\n".join(
        [x if i != 8 else x.rsplit(",", 1)[0] for i, x in enumerate(BASE_CSV.split("\n"))]),
        "refuse", fam, line=9, column=3)
    add("delimited/ragged_trailing_delimiter_rows.csv", csv(body=[r + "," for r in rows()]), "refuse", fam,
        line=2, column=4)
    add("delimited/trailing_delimiter_everywhere.csv", csv(header="t,mx,my,", body=[r + "," for r in rows()]),
        "accept", fam, samples=N, channels=BASE_CHANNELS, note="an empty unnamed last column")
    add("delimited/ragged_empty_fields.csv", replace_cell(BASE_CSV, 7, 2, ""), "refuse", fam, line=7, column=2)
    add("delimited/ragged_only_commas.csv", "\n".join(BASE_CSV.split("\n")[:5] + [",,"] +
                                                     BASE_CSV.split("\n")[5:]), "refuse", fam, line=6, column=1)
    add("delimited/ragged_whitespace.txt", "t mx my\n" + "\n".join(
        [r.replace(",", " ") + (" 9" if i == 4 else "") for i, r in enumerate(rows())]) + "\n",
        "refuse", fam, line=6, column=4)
    add("delimited/blank_lines_inside.csv", BASE_CSV.replace("\n5,", "\n\n\n   \n5,", 1), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/ragged_1000_fields.csv", replace_cell(BASE_CSV, 4, 3, ",".join(["1"] * 998)), "refuse", fam,
        line=4, column=4)

    fam = "long_cells"
    add("delimited/long_number_70k_ones.csv", replace_cell(BASE_CSV, 5, 2, "1" * 70_000), "refuse", fam,
        line=5, column=2, note="a 70,000-digit integer is far above the double range")
    add("delimited/long_number_70k_zeros.csv", replace_cell(BASE_CSV, 5, 2, "0" * 70_000 + "7"), "accept", fam,
        samples=N, channels=BASE_CHANNELS, note="leading zeros: the value is 7")
    add("delimited/long_text_cell_70k.csv", csv(header="t,mx,my,note", body=[
        r + ("," + "x" * 70_000 if i == 3 else ",y") for i, r in enumerate(rows())]), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/long_header_name_70k.csv", csv(header="t,mx,my," + "n" * 70_000, body=[r + ",0" for r in rows()]),
        "either", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/long_comment_70k.csv", "#" + "c" * 70_000 + "\n" + BASE_CSV, "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("delimited/long_garbage_cell.csv", replace_cell(BASE_CSV, 5, 3, "1.2" * 25_000), "refuse", fam,
        line=5, column=3)
    add("delimited/long_quoted_unterminated.csv", replace_cell(BASE_CSV, 5, 3, '"' + "9" * 70_000), "either", fam,
        line=5, column=3)

    fam = "line_endings"
    add("delimited/cr_only.csv", BASE_CSV.replace("\n", "\r"), "either", fam, line=1, samples=N,
        channels=BASE_CHANNELS, note="classic Mac line ends")
    add("delimited/crlf.csv", BASE_CSV.replace("\n", "\r\n"), "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/cr_cr_lf.csv", BASE_CSV.replace("\n", "\r\r\n"), "either", fam, samples=N,
        channels=BASE_CHANNELS)
    mixed = BASE_CSV.split("\n")
    add("delimited/mixed_line_ends.csv", "".join(x + ("\r\n" if i % 2 else "\n") for i, x in enumerate(mixed[:-1])),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/lf_cr_reversed.csv", BASE_CSV.replace("\n", "\n\r"), "either", fam, samples=N,
        channels=BASE_CHANNELS)
    add("delimited/form_feeds.csv", BASE_CSV.replace("\n", "\n\f", 3), "either", fam, samples=N,
        channels=BASE_CHANNELS)
    add("delimited/vertical_tab_cell.csv", replace_cell(BASE_CSV, 5, 2, "\v12"), "either", fam, line=5,
        column=2, samples=N, channels=BASE_CHANNELS)
    add("delimited/cr_only_whitespace.txt", BASE_CSV.replace(",", " ").replace("\n", "\r"), "either", fam,
        line=1, samples=N, channels=BASE_CHANNELS)

    fam = "header_oddities"
    add("delimited/no_header.csv", "\n".join(rows()) + "\n", "refuse", fam, line=1)
    add("delimited/header_repeated_mid_file.csv", BASE_CSV.replace("\n5,", "\nt,mx,my\n5,", 1), "refuse", fam,
        line=12, column=1)
    add("delimited/empty_header_names.csv", csv(header=",,"), "refuse", fam, line=1)
    add("delimited/seventeen_preamble_lines.csv", "".join(f"k{i},{i}\n" for i in range(17)) + BASE_CSV,
        "refuse", fam, line=1)
    add("delimited/sixteen_preamble_lines.csv", "".join(f"k{i},{i}\n" for i in range(16)) + BASE_CSV,
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/quoted_delimiter_in_name.csv", csv(header='t,"mx,raw",my'), "refuse", fam, line=1)
    add("delimited/header_1000_columns.csv", csv(header="t,mx,my," + ",".join(f"c{i}" for i in range(997)),
                                                 body=[r + ",0" * 997 for r in rows()]),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("delimited/escaped_quotes_header.csv", csv(header='t,"m""x",my'), "refuse", fam, line=1)
    add("delimited/json_sent_as_csv.csv", '[{"t":0,"mx":1,"my":2}]\n', "refuse", fam, line=1,
        note="JSON bytes announced as text/csv")
    add("delimited/nmea_sent_as_csv.csv", "$HCHDG,85.8,0.0,E,0.0,E*77\n", "refuse", fam, line=1)
    add("delimited/html_page.csv", "<!DOCTYPE html><html><body>t,mx,my</body></html>\n", "refuse", fam, line=1)
    add("delimited/only_delimiters.csv", ",,,,\n,,,,\n;;;;\n", "refuse", fam, line=1)


# ---------------------------------------------------------------- JSON

def json_rows(n=N, extra=None):
    items = []
    for i in range(n):
        mx, my = circle(i, n)
        item = f'{{"t": {i * 0.5:g}, "mx": {mx:.3f}, "my": {my:.3f}}}'
        items.append("  " + item)
    return "[\n" + ",\n".join(items) + "\n]\n"


def json_columns(n=N):
    t = ", ".join(f"{i * 0.5:g}" for i in range(n))
    mx = ", ".join(f"{circle(i, n)[0]:.3f}" for i in range(n))
    my = ", ".join(f"{circle(i, n)[1]:.3f}" for i in range(n))
    return f'{{\n  "metadata": {{"unit": "uT"}},\n  "samples": {{\n    "t": [{t}],\n    "mx": [{mx}],\n    "my": [{my}]\n  }}\n}}\n'


ROWS = json_rows()
COLS = json_columns()


def row_value(i, key="mx"):
    """The text of samples[i][key] in ROWS."""
    mx, my = circle(i)
    return {"t": f"{i * 0.5:g}", "mx": f"{mx:.3f}", "my": f"{my:.3f}"}[key]


def set_row(text, i, key, value):
    line = text.split("\n")[i + 1]
    old = f'"{key}": {row_value(i, key)}'
    assert old in line, (old, line)
    return text.replace(line, line.replace(old, f'"{key}": {value}', 1), 1)


def json_files():
    fam = "json_valid"
    add("json/rows.json", ROWS, "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/columns.json", COLS, "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/rows_bom.json", b"\xef\xbb\xbf" + ROWS.encode(), "accept", "bom", samples=N, channels=BASE_CHANNELS)
    add("json/columns_cr_only.json", COLS.replace("\n", "\r"), "accept", "line_endings", samples=N,
        channels=BASE_CHANNELS, note="CR is JSON whitespace")
    add("json/rows_one_line.json", ROWS.replace("\n", ""), "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/quoted_numbers.json", ROWS.replace('"mx": 150.000', '"mx": " 150.000 "'), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("json/big_integer.json", set_row(ROWS, 3, "mx", "123456789012345678901234567890"), "accept", fam,
        samples=N, channels=BASE_CHANNELS)
    add("json/number_forms.json", set_row(set_row(set_row(ROWS, 1, "mx", "-0"), 2, "mx", "1E5"), 3, "mx", "1e+2"),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/valid_unicode_note.json", ROWS.replace('"t": 0,', '"note": "Kompaß \\u00b0 ✓", "t": 0,', 1),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/data_key.json", '{"data": ' + ROWS + "}", "accept", fam, samples=N, channels=BASE_CHANNELS)

    fam = "json_truncated"
    for cut in [1, 2, 5, 12, 20, 33, 60, 100, 250, 500, len(ROWS) // 2, len(ROWS) - 3, len(ROWS) - 2]:
        while ROWS[cut - 1] in "\n ":
            cut += 1  # a cut right after a line end would report the next line
        if f"json/rows_cut_{cut}.json" in written or not ROWS[cut:].strip():
            continue  # a duplicate, or the whole document
        text = ROWS[:cut]
        line = text.count("\n") + 1
        col = len(text) - (text.rfind("\n") + 1)
        add(f"json/rows_cut_{cut}.json", text, "refuse", fam, line=line, column=[max(1, col), col + 1])
    for cut in [1, 14, 40, 90, 200, len(COLS) // 2, len(COLS) - 4]:
        while COLS[cut - 1] in "\n ":
            cut += 1
        if f"json/columns_cut_{cut}.json" in written or not COLS[cut:].strip():
            continue
        text = COLS[:cut]
        line = text.count("\n") + 1
        col = len(text) - (text.rfind("\n") + 1)
        add(f"json/columns_cut_{cut}.json", text, "refuse", fam, line=line, column=[max(1, col), col + 1])

    fam = "json_numbers"
    for name, value, expect in [("1e400", "1e400", "refuse"), ("minus_1e400", "-1e400", "refuse"),
                                ("1e99999", "1e99999", "refuse"), ("400_digits", "9" * 400, "refuse"),
                                ("1e308", "1e308", "either"), ("minus_1e308", "-1e308", "either"),
                                ("1e-320", "1e-320", "either"), ("1e-400", "1e-400", "either")]:
        text = set_row(ROWS, 5, "mx", value)
        line, col = where(text, value if not value.startswith("9") else "9" * 400)
        add(f"json/rows_mx_{name}.json", text, expect, fam, line=line, column=col, samples=N,
            channels=BASE_CHANNELS)
    text = COLS.replace("[0, ", "[1e400, ", 1)
    add("json/columns_t_1e400.json", text, "refuse", fam, *(()),
        line=where(text, "1e400")[0], column=where(text, "1e400")[1])
    text = set_row(ROWS, 7, "my", '"1e400"')
    add("json/rows_quoted_1e400.json", text, "refuse", fam, line=where(text, '"1e400"')[0],
        column=where(text, '"1e400"')[1])
    text = ROWS.replace('"t": 0,', '"t": 0, "heading_rad": 1e308,', 1)
    add("json/rows_heading_rad_1e308.json", text.replace('"t": 0.5,', '"t": 0.5, "heading_rad": 1,'),
        "refuse", fam, line="any",
        note="every row after the first lacks heading_rad, and 1e308 rad overflows")

    fam = "json_nan_inf"
    for name, value in [("NaN", "NaN"), ("nan", "nan"), ("Infinity", "Infinity"), ("minus_Infinity", "-Infinity"),
                        ("inf", "inf"), ("undefined", "undefined"), ("hex", "0x10"), ("plus", "+1"),
                        ("leading_zero", "012"), ("dot_only", "."), ("trailing_dot", "1."), ("double_minus", "--1")]:
        text = set_row(ROWS, 4, "mx", value)
        line, col = where(text, f'"mx": {value}')
        col = [col[0] + 6, col[1] + 1]
        add(f"json/rows_literal_{name}.json", text, "refuse", fam, line=line, column=col)
    for name, value in [("nan", '"nan"'), ("inf", '"inf"'), ("minus_infinity", '"-Infinity"'), ("empty", '""')]:
        text = set_row(ROWS, 6, "my", value)
        line, col = where(text, value, 1)
        add(f"json/rows_string_{name}.json", text, "refuse", fam, line=line, column=col)

    fam = "json_wrong_types"
    for name, doc in [("number", "42"), ("string", '"t,mx,my"'), ("null", "null"), ("true", "true"),
                      ("empty_array", "[]"), ("empty_object", "{}"), ("array_of_numbers", "[1, 2, 3, 4, 5]"),
                      ("array_of_arrays", "[[0, 1, 2], [1, 2, 3]]"), ("array_of_strings", '["a", "b"]'),
                      ("samples_number", '{"samples": 5}'), ("samples_null", '{"samples": null}'),
                      ("samples_string", '{"samples": "x"}'), ("data_true", '{"data": true}'),
                      ("metadata_only", '{"metadata": {"unit": "uT"}}'),
                      ("metadata_array", '{"metadata": [], "samples": ' + ROWS.strip() + "}"),
                      ("metadata_string", '{"metadata": "uT", "samples": ' + ROWS.strip() + "}"),
                      ("columns_scalars", '{"mx": 1, "my": 2}'),
                      ("columns_mx_scalar", '{"mx": 5, "my": [1, 2, 3, 4, 5]}'),
                      ("nested_samples", '{"samples": {"samples": ' + ROWS.strip() + "}}")]:
        add(f"json/type_{name}.json", doc, "refuse", fam)
    for name, value in [("true", "true"), ("false", "false"), ("null", "null"), ("array", "[1]"),
                        ("object", '{"v": 1}'), ("nested_array", "[[[[[[[[[[1]]]]]]]]]]")]:
        text = set_row(ROWS, 9, "mx", value)
        line, col = where(text, f'"mx": {value}')
        add(f"json/rows_mx_{name}.json", text, "refuse", fam, line=line,
            column=[col[0] + 6, col[0] + 6 + len(value)])
        text = COLS.replace(f"{circle(3)[0]:.3f}", value, 1)
        line, col = where(text, value)
        add(f"json/columns_mx_{name}.json", text, "refuse", fam, line=line, column=col)
    lines = ROWS.split("\n")
    lines[8] = "  5,"
    text = "\n".join(lines)
    add("json/rows_item_number.json", text, "refuse", fam, line=9, column=[3, 4])
    lines = ROWS.split("\n")
    lines[8] = '  "sample",'
    add("json/rows_item_string.json", "\n".join(lines), "refuse", fam, line=9, column=[3, 11])
    lines = ROWS.split("\n")
    lines[6] = lines[6].replace('"my"', '"m_y_missing"')
    add("json/rows_key_missing.json", "\n".join(lines), "refuse", fam, line=7, column="any")
    add("json/rows_first_empty_object.json", ROWS.replace("[\n", "[\n  {},\n", 1), "refuse", fam)
    add("json/columns_ragged.json", COLS.replace(", 11.5]", "]", 1), "refuse", fam)
    add("json/columns_empty_arrays.json", '{"t": [], "mx": [], "my": []}', "refuse", fam)
    add("json/columns_wrong_key_type.json", '{"mx": [1,2,3,4,5], "my": {"0": 1}}', "refuse", fam)

    fam = "json_syntax"
    for name, text, marker in [
        ("trailing_comma", ROWS.replace("}\n]", "},\n]"), "]"),
        ("single_quotes", ROWS.replace('"mx": 150.000', "'mx': 150.000"), "'mx'"),
        ("comment_line", ROWS.replace("[\n", "[\n  // swing\n", 1), "//"),
        ("block_comment", ROWS.replace("[\n", "[ /* c */\n", 1), "/*"),
        ("unquoted_key", ROWS.replace('"mx": 150.000', "mx: 150.000"), "mx: 150"),
        ("trailing_garbage", ROWS + "x\n", "x\n"),
        ("two_documents", ROWS + ROWS, "[\n", ),
        ("leading_garbage", "#!" + ROWS, "#!"),
        ("raw_tab_in_string", ROWS.replace('"mx": 150.000', '"m\tx": 150.000'), "\t"),
        ("raw_newline_in_string", ROWS.replace('"t": 0,', '"note": "a\nb", "t": 0,', 1), "b\""),
        ("lone_surrogate", ROWS.replace('"t": 0,', '"note": "\\ud800", "t": 0,', 1), "\\ud800"),
        ("bad_escape", ROWS.replace('"t": 0,', '"note": "\\x41", "t": 0,', 1), "\\x41"),
        ("missing_colon", ROWS.replace('"mx": 150.000', '"mx" 150.000'), "150.000"),
        ("missing_comma", ROWS.replace('"mx": 150.000,', '"mx": 150.000'), '"my"'),
        ("unbalanced_close", ROWS + "]", "]"),
        ("object_in_array_unclosed", ROWS.replace("-20.000}", "-20.000", 1), ","),
    ]:
        occurrence = 2 if name in ("two_documents",) else 1
        if name == "trailing_comma":
            line, col = len(text.rstrip("\n").split("\n")), [1, 2]
        elif name == "unbalanced_close":
            line, col = text.count("\n") + 1, [1, 2]
        elif name == "object_in_array_unclosed":
            line, col = 3, "any"
        elif name == "raw_newline_in_string":
            line, col = "any", "any"  # the offending byte ends line 2
        elif name == "lone_surrogate":
            line, col = where(text, marker)
            col = [col[0], col[1] + 2]
        elif name == "missing_comma":
            line, col = where(text, '"my"', 1)  # the string that should have followed a comma
        else:
            line, col = where(text, marker, occurrence)
        add(f"json/syntax_{name}.json", text, "refuse", fam, line=line, column=col)

    fam = "invalid_utf8"
    for name, bad in [("ff", b"\xff"), ("overlong", b"\xc0\xaf"), ("surrogate", b"\xed\xa0\x80"),
                      ("cut", b"\xe2\x82"), ("continuation", b"\x80")]:
        data = ROWS.replace('"t": 0,', '"note": "ab@cd", "t": 0,', 1).encode().replace(b"@", bad)
        text = ROWS.replace('"t": 0,', '"note": "ab@cd", "t": 0,', 1)
        line, col = where(text, "@")
        add(f"json/utf8_{name}_in_string.json", data, "refuse", fam, line=line, column=[col[0] - 3, col[1] + 3])
    text = ROWS.replace('"mx"', '"m@x"', 1)
    line, col = where(text, "@")
    add("json/utf8_in_key.json", text.encode().replace(b"@", b"\xfe"), "refuse", fam, line=line,
        column=[col[0] - 2, col[1] + 2])
    text = COLS.replace('"uT"', '"u@T"')
    line, col = where(text, "@")
    add("json/utf8_in_metadata.json", text.encode().replace(b"@", b"\xc3("), "refuse", fam, line=line,
        column=[col[0] - 2, col[1] + 3])
    text = ROWS.replace("[\n", "[\n@", 1)
    add("json/utf8_outside_string.json", text.encode().replace(b"@", b"\xff"), "refuse", fam, line=2,
        column=[1, 2])
    add("json/nul_in_string.json", ROWS.replace('"mx"', '"m\x00x"', 1), "refuse", "nul")
    add("json/nul_after_document.json", ROWS + "\x00", "refuse", "nul")
    add("json/utf16le_bom.json", b"\xff\xfe" + ROWS.encode("utf-16-le"), "refuse", "bom")
    add("json/bom_double.json", b"\xef\xbb\xbf\xef\xbb\xbf" + ROWS.encode(), "either", "bom", line=1,
        column=[1, 2], samples=N, channels=BASE_CHANNELS)
    add("json/bom_partial.json", b"\xef\xbb" + ROWS.encode(), "refuse", "bom", line=1, column=[1, 3])
    add("json/escaped_nul_key.json", ROWS.replace('"t": 0,', '"n\\u0000te": 1, "t": 0,', 1), "either",
        "nul", samples=N, channels=BASE_CHANNELS, note="an escaped NUL is valid JSON")

    fam = "json_deep"
    for depth in (100_000,):
        add(f"json/deep_open_{depth}.json", "[" * depth, "refuse", fam, line=1, column="any")
    add("json/deep_balanced_60000.json", "[" * 60_000 + "]" * 60_000, "refuse", fam, line=1, column="any")
    add("json/deep_objects_20000.json", '{"a":' * 20_000 + "1" + "}" * 20_000, "refuse", fam, line=1, column="any")
    for depth in (50_000, 100_000):
        text = '[{"t":0,"mx":' + "[" * depth + "]" * depth + ',"my":1}]'
        add(f"json/deep_in_value_{depth}.json", text, "refuse", fam, line=1, column="any",
            note="the reproduction of the stack overflow")
    text = '[{"t":0,"mx":' + "[" * 1000 + "]" * 1000 + ',"my":1}]'
    add("json/deep_in_value_1000.json", text, "refuse", fam, line=1, column="any")
    text = '[{"t":0,"mx":' + "[" * 40 + "1" + "]" * 40 + ',"my":1}]'
    add("json/deep_in_value_40.json", text, "refuse", fam, line=1, column=[14, 14 + 82])
    text = ROWS.replace('"t": 0,', '"extra": ' + "[" * 30_000 + "]" * 30_000 + ', "t": 0,', 1)
    add("json/deep_in_unused_key.json", text, "refuse", fam, line=2, column="any")
    text = '{"metadata": ' + '{"a":' * 10_000 + "1" + "}" * 10_000 + ', "samples": ' + ROWS.strip() + "}"
    add("json/deep_in_metadata.json", text, "refuse", fam, line=1, column="any")
    text = '{"samples": ' + "[" * 30_000 + ROWS.strip() + "]" * 30_000 + "}"
    add("json/deep_around_samples.json", text, "refuse", fam, line=1, column="any")
    add("json/long_string_value_quoted.json", '[{"t":0,"mx":1,"my":"' + "q" * 70_000 + '"}]',
        "refuse", fam, line=1, column="any", note="a refusal must not quote 70 KB back")
    add("json/wide_value_quoted.json", '[{"t":0,"mx":[[' + ",".join(["12345"] * 20_000) + ']],"my":1}]',
        "refuse", fam, line=1, column="any", note="a shallow but wide value: not quoted back whole")

    fam = "time_backwards"
    text = set_row(ROWS, 10, "t", "1")
    line, col = where(text, '"t": 1,', 2)  # samples[2] holds the first t = 1
    add("json/rows_time_backwards.json", text, "refuse", fam, line=line, column=[col[0] + 5, col[0] + 6])
    text = COLS.replace(", 5, 5.5,", ", 5, 4.25,", 1)
    line, col = where(text, ", 4.25,")
    add("json/columns_time_backwards.json", text, "refuse", fam, line=line, column=[col[0] + 2, col[0] + 6])

    fam = "duplicate_columns"
    add("json/rows_duplicate_key.json", ROWS.replace('"my":', '"mx": 1, "my":'), "either", fam, samples=N,
        channels=BASE_CHANNELS, note="duplicate object keys: RFC 8259 leaves it to the reader")
    add("json/rows_alias_duplicate.json", ROWS.replace('"my":', '"mag_x": 1, "my":'), "refuse", fam)
    add("json/columns_alias_duplicate.json", COLS.replace('"my":', '"magx": [1], "my":'), "refuse", fam)

    fam = "long_cells"
    add("json/long_string_70k.json", ROWS.replace('"t": 0,', '"note": "' + "z" * 70_000 + '", "t": 0,', 1),
        "accept", fam, samples=N, channels=BASE_CHANNELS)
    add("json/long_key_70k.json", ROWS.replace('"t": 0,', '"' + "k" * 70_000 + '": 1, "t": 0,', 1),
        "either", fam, samples=N, channels=BASE_CHANNELS)
    text = set_row(ROWS, 2, "mx", "1" * 70_000)
    add("json/long_number_70k.json", text, "refuse", fam, line=4, column="any")
    add("json/many_empty_arrays.json", "[" + ",".join(["[]"] * 20_000) + "]", "refuse", fam, line=1,
        column=[2, 3], note="30 MB of this is built at run time")
    add("json/many_empty_objects.json", "[" + ",".join(["{}"] * 20_000) + "]", "refuse", fam)

    add("json/csv_sent_as_json.json", BASE_CSV, "refuse", "wrong_content_type", line=1, column=[1, 2])


# ---------------------------------------------------------------- NMEA

def checksum(body):
    value = 0
    for byte in body.encode("latin-1") if isinstance(body, str) else body:
        value ^= byte
    return value


def sentence(body, *, lower=False):
    cs = f"{checksum(body):02X}"
    return f"${body}*{cs.lower() if lower else cs}"


def xdr(i, n=N):
    mx, my = circle(i, n)
    pitch, roll = -1.0 + 0.05 * i, 0.5 - 0.02 * i
    return (f"HCXDR,A,{pitch:.2f},D,PITCH,A,{roll:.2f},D,ROLL,G,{mx:.1f},,MAGX,G,{my:.1f},,MAGY,"
            f"G,{400 + i % 3:.1f},,MAGZ")


NMEA_CHANNELS = ["t", "mx", "my", "mz", "pitch", "roll"]


def nmea_lines(n=N, stamp=True, lower=False):
    return [(f"{i * 0.1:.2f} " if stamp else "") + sentence(xdr(i, n), lower=lower) for i in range(n)]


def nmea(lines, end="\n"):
    return end.join(lines) + end


BASE_NMEA = nmea(nmea_lines())


def nmea_files():
    fam = "nmea_valid"
    add("nmea/base.nmea", BASE_NMEA, "accept", fam, samples=N, channels=NMEA_CHANNELS)
    add("nmea/lowercase_checksum.nmea", nmea(nmea_lines(lower=True)), "accept", fam, samples=N,
        channels=NMEA_CHANNELS)
    add("nmea/crlf.nmea", BASE_NMEA.replace("\n", "\r\n"), "accept", "line_endings", samples=N,
        channels=NMEA_CHANNELS)
    add("nmea/no_timestamps.nmea", nmea(nmea_lines(stamp=False)), "accept", fam, samples=N,
        channels=["mx", "my", "mz", "pitch", "roll"])
    lines = nmea_lines()
    lines[3] = sentence(xdr(3))
    add("nmea/partial_timestamps.nmea", nmea(lines), "accept", fam, samples=N,
        channels=["mx", "my", "mz", "pitch", "roll"], note="time is dropped with a warning")
    lines = [x.replace(" $", ",$") for x in nmea_lines()]
    add("nmea/comma_timestamps.nmea", nmea(lines), "accept", fam, samples=N, channels=NMEA_CHANNELS)
    lines = nmea_lines()
    add("nmea/with_unused_sentences.nmea", nmea([lines[0], "$HCHDG,85.8,0.0,E,0.0,E*77", sentence("HCHDT,86.2,T")] +
                                                 lines[1:]), "accept", fam, samples=N, channels=NMEA_CHANNELS)
    ccd = [sentence(f"PTNTCCD,{i * 10},{-i * 5},{int(circle(i)[0])},{int(circle(i)[1])},1964,1964,86.3")
           for i in range(N)]
    add("nmea/ccd_only.nmea", nmea(ccd), "accept", fam, samples=N, channels=["mx", "my", "mz", "pitch", "roll"])
    add("nmea/bom.nmea", b"\xef\xbb\xbf" + BASE_NMEA.encode(), "accept", "bom", samples=N, channels=NMEA_CHANNELS)
    add("nmea/negative_times.nmea", nmea([f"{-10 + i * 0.1:.2f} " + sentence(xdr(i)) for i in range(N)]),
        "accept", fam, samples=N, channels=NMEA_CHANNELS)
    add("nmea/leading_blanks.nmea", nmea(["   \t" + x for x in nmea_lines()]), "accept", fam, samples=N,
        channels=NMEA_CHANNELS)

    fam = "nmea_checksum"
    lines = nmea_lines()
    bad = [x[:-2] + ("00" if x[-2:] != "00" else "01") for x in lines]
    add("nmea/all_bad_checksums.nmea", nmea(bad), "refuse", fam, line=1)
    add("nmea/one_bad_checksum.nmea", nmea(lines[:5] + [bad[5]] + lines[6:]), "accept", fam, samples=N - 1,
        channels=NMEA_CHANNELS)
    add("nmea/half_bad_checksums.nmea", nmea([b if i % 2 else x for i, (x, b) in enumerate(zip(lines, bad))]),
        "accept", fam, samples=N // 2, channels=NMEA_CHANNELS)
    add("nmea/no_checksums.nmea", nmea([x.rsplit("*", 1)[0] for x in lines]), "refuse", fam, line=1)
    add("nmea/star_without_digits.nmea", nmea([x[:-2] for x in lines]), "refuse", fam, line=1)
    add("nmea/one_digit_checksum.nmea", nmea([x[:-1] for x in lines]), "refuse", fam, line=1)
    add("nmea/three_digit_checksum.nmea", nmea([x + "0" for x in lines]), "refuse", fam, line=1)
    add("nmea/non_hex_checksum.nmea", nmea([x[:-2] + "GZ" for x in lines]), "refuse", fam, line=1)
    add("nmea/only_4_good.nmea", nmea(lines[:4] + bad[4:]), "refuse", fam, note="4 samples are too few")
    add("nmea/five_good.nmea", nmea(bad[:19] + lines[19:]), "accept", fam, samples=5, channels=NMEA_CHANNELS)
    add("nmea/checksum_spaces.nmea", nmea([x.replace("*", "* ") for x in lines]), "either", fam, line=1,
        samples=N, channels=NMEA_CHANNELS)

    fam = "nmea_truncated"
    add("nmea/last_sentence_cut.nmea", "\n".join(lines[:-1] + [lines[-1][:40]]), "accept", fam, samples=N - 1,
        channels=NMEA_CHANNELS)
    add("nmea/last_sentence_cut_at_star.nmea", "\n".join(lines[:-1] + [lines[-1][:-2]]), "accept", fam,
        samples=N - 1, channels=NMEA_CHANNELS)
    add("nmea/every_sentence_cut.nmea", nmea([x[: len(x) // 2] for x in lines]), "refuse", fam, line=1)
    cut_ok = [f"{i * 0.1:.2f} " + sentence(",".join(xdr(i).split(",")[:6])) for i in range(N)]
    add("nmea/cut_with_valid_checksum.nmea", nmea(cut_ok), "refuse", fam, line=1,
        note="checksum right but the fields stop mid-group")
    add("nmea/dollar_only.nmea", "$\n$\n$\n", "refuse", fam, line=1)
    add("nmea/dollar_star.nmea", "$*00\n", "refuse", fam, note="a valid empty sentence, no magnetometer")
    add("nmea/empty_xdr.nmea", nmea([sentence("HCXDR")] * 3), "refuse", fam, line=1)
    add("nmea/timestamp_only.nmea", "0.10 \n0.20 $\n", "refuse", fam, line="any")
    add("nmea/garbage_lines.nmea", nmea(["garbage"] + lines[:12] + ["$$$$$$", "*****"] + lines[12:]), "accept",
        fam, samples=N, channels=NMEA_CHANNELS)
    add("nmea/mag_x_only.nmea", nmea([f"{i * 0.1:.2f} " + sentence(f"HCXDR,G,{i}.0,,MAGX") for i in range(N)]),
        "refuse", fam, note="no MAGY: no magnetometer sample")
    add("nmea/attitude_only.nmea", nmea([sentence("PTNTHPR,85.9,N,-0.9,N,0.7,N")] * 8), "refuse", fam)
    sat = [f"{i * 0.1:.2f} " + sentence(xdr(i).replace(f"G,{circle(i)[0]:.1f},,MAGX", "G,,,MAGX")) for i in range(N)]
    add("nmea/all_saturated.nmea", nmea(sat), "refuse", fam, note="null MAGX is a saturated reading")
    add("nmea/ccd_wrong_field_count.nmea", nmea([sentence("PTNTCCD,1,2,3")] * 6), "refuse", fam, line=1)

    fam = "time_backwards"
    lines = nmea_lines()
    lines[9] = "0.05 " + sentence(xdr(9))
    add("nmea/time_backwards.nmea", nmea(lines), "refuse", fam, line=10, column=[1, 1])
    lines = nmea_lines()
    lines[N - 1] = "-1e300 " + sentence(xdr(N - 1))
    add("nmea/time_backwards_last.nmea", nmea(lines), "refuse", fam, line=N, column=[1, 1])
    add("nmea/time_equal.nmea", nmea(["5.00 " + sentence(xdr(i)) for i in range(N)]), "accept", fam, samples=N,
        channels=NMEA_CHANNELS)

    fam = "huge_numbers"
    for name, value in [("1e400", "1e400"), ("nan", "nan"), ("inf", "inf"), ("1e308", "1e308")]:
        lines = nmea_lines()
        lines[7] = f"{0.7:.2f} " + sentence(xdr(7).replace(f"G,{circle(7)[0]:.1f},,MAGX", f"G,{value},,MAGX"))
        add(f"nmea/magx_{name}.nmea", nmea(lines), "either", fam, line=8,
            samples=N if name == "1e308" else N - 1, channels=NMEA_CHANNELS)
    lines = nmea_lines()
    lines[4] = "1e400 " + sentence(xdr(4))
    add("nmea/timestamp_1e400.nmea", nmea(lines), "either", fam, line=5, samples=N - 1, channels=NMEA_CHANNELS)
    add("nmea/all_timestamps_nan.nmea", nmea(["nan " + sentence(xdr(i)) for i in range(N)]), "refuse", fam,
        line=1)

    fam = "invalid_utf8"
    data = BASE_NMEA.encode().split(b"\n")
    body = xdr(6).encode() + b",\xff,1.0,,NOTE"
    data[6] = b"0.60 $" + body + b"*" + f"{checksum(body):02X}".encode()
    add("nmea/utf8_in_sentence.nmea", b"\n".join(data), "refuse", fam, line=7,
        note="the checksum is right, the bytes are not UTF-8")
    data = BASE_NMEA.encode().split(b"\n")
    add("nmea/utf8_in_comment.nmea", b"# HMR\xc0\xaf\n" + b"\n".join(data), "refuse", fam, line=1)
    data = BASE_NMEA.encode().split(b"\n")
    data.insert(3, b"\xfe\xfe\xfe")
    add("nmea/utf8_garbage_line.nmea", b"\n".join(data), "refuse", fam, line=4)
    data = BASE_NMEA.encode()
    add("nmea/utf8_cut_at_end.nmea", data + b"\xe2", "refuse", fam, line=N + 1)

    fam = "nul"
    add("nmea/nul_in_sentence.nmea", BASE_NMEA.replace("MAGY", "MA\x00GY", 1), "refuse", fam)
    add("nmea/nul_between_lines.nmea", BASE_NMEA.replace("\n", "\n\x00", 1), "refuse", fam)

    fam = "line_endings"
    add("nmea/cr_only.nmea", BASE_NMEA.replace("\n", "\r"), "either", fam, samples=N, channels=NMEA_CHANNELS)
    add("nmea/no_line_ends.nmea", BASE_NMEA.replace("\n", ""), "either", fam, samples=N, channels=NMEA_CHANNELS)

    fam = "long_cells"
    groups = ",".join(["G,1.0,,MAGQ"] * 5_000)
    lines = nmea_lines()
    add("nmea/long_sentence_60k.nmea", nmea(lines[:3] + ["0.25 " + sentence("HCXDR," + groups)] + lines[3:]),
        "either", fam, samples=N, channels=NMEA_CHANNELS)
    add("nmea/long_timestamp.nmea", nmea(lines[:3] + ["1" * 70_000 + " " + sentence(xdr(3))] + lines[4:]),
        "either", fam, line=4, samples=N - 1, channels=NMEA_CHANNELS)
    add("nmea/long_garbage_line.nmea", nmea(lines[:5] + ["x" * 70_000] + lines[5:]), "either", fam, line=6,
        samples=N, channels=NMEA_CHANNELS)

    fam = "mixed_formats"
    add("nmea/csv_then_nmea.txt", BASE_CSV + BASE_NMEA, "refuse", fam, line=N + 2, column="any",
        content_type="text/plain", note="auto-detected as CSV")
    add("nmea/nmea_then_csv.txt", BASE_NMEA + BASE_CSV, "either", fam, samples=N, channels=NMEA_CHANNELS,
        content_type="text/plain", note="auto-detected as NMEA; the CSV lines are bad sentences")
    add("nmea/nmea_detected.txt", BASE_NMEA.replace("0.00 ", "0.001 ", 1), "accept", fam, samples=N,
        channels=NMEA_CHANNELS, content_type="text/plain")
    add("nmea/json_then_nmea.txt", ROWS + BASE_NMEA, "refuse", fam, line=N + 3, column="any",
        content_type="text/plain")
    add("nmea/nmea_as_json.nmea", BASE_NMEA + " ", "refuse", "wrong_content_type", line=1, column="any",
        content_type="application/json")


# ---------------------------------------------------------------- binary

def binary_files():
    fam = "binary"
    rng = random.Random(20261216)
    for size in (1, 2, 7, 100, 1000, 4096, 65536):
        add(f"binary/random_{size}.bin", bytes(rng.randrange(256) for _ in range(size)), "refuse", fam,
            status=[415, 422])
    for size in (64, 5000):
        add(f"binary/random_no_nul_{size}.bin", bytes(rng.randrange(1, 256) for _ in range(size)), "refuse", fam,
            status=[415, 422])
    high = bytes(rng.randrange(128, 256) for _ in range(3000))
    add("binary/high_bytes.bin", high, "refuse", fam, status=[415, 422])
    for name, head in [("png", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"), ("gzip", b"\x1f\x8b\x08\x00\x00\x00\x00\x00"),
                       ("zip", b"PK\x03\x04\x14\x00\x00\x00"), ("elf", b"\x7fELF\x02\x01\x01\x00"),
                       ("sqlite", b"SQLite format 3\x00"), ("pdf", b"%PDF-1.7\n%\xe2\xe3\xcf\xd3\n"),
                       ("xlsx_like", b"PK\x03\x04\n\x00\x00\x00\x00\x00[Content_Types].xml")]:
        add(f"binary/{name}.bin", head + bytes(rng.randrange(256) for _ in range(512)), "refuse", fam,
            status=[415, 422])
    # Binary dressed up as a log: content type and a leading header.
    noise = bytes(b for b in (rng.randrange(1, 256) for _ in range(900)) if b not in b"\n\r#/")
    add("binary/csv_header_then_binary.csv", b"t,mx,my\n" + noise,
        "refuse", fam, line=2)
    add("binary/json_start_then_binary.json", b'[{"t": 0, "mx": ' + bytes(rng.randrange(128, 256) for _ in range(300)),
        "refuse", fam, line=1, column="any")
    add("binary/nmea_start_then_binary.nmea", b"$HCXDR," + bytes(rng.randrange(128, 256) for _ in range(300)),
        "refuse", fam, line=1)
    add("binary/control_chars.csv", bytes(range(1, 32)) * 20, "refuse", fam)
    add("binary/del_chars.csv", b"t,mx,my\n" + b"\x7f,\x7f,\x7f\n" * 6, "refuse", fam, line=2, column=1)


def main():
    for folder in FOLDERS:
        shutil.rmtree(os.path.join(HERE, folder), ignore_errors=True)
        os.makedirs(os.path.join(HERE, folder))
    delimited()
    json_files()
    nmea_files()
    binary_files()
    for name, data in written.items():
        with open(os.path.join(HERE, name), "wb") as out:
            out.write(data)
    with open(os.path.join(HERE, "manifest.json"), "w", encoding="utf-8") as out:
        # One entry a line: small, and a diff shows which expectation changed.
        out.write('{"files": [\n')
        out.write(",\n".join(json.dumps(e, sort_keys=True, ensure_ascii=True) for e in entries))
        out.write("\n]}\n")
    total = sum(len(d) for d in written.values())
    print(f"{len(entries)} files, {total} bytes", file=sys.stderr)


if __name__ == "__main__":
    main()
