// SPDX-License-Identifier: Apache-2.0
// Label tables: the three formats on excerpts of real files and on bad
// input, the JSON round trip, the transfer function a table gives, the
// counts of a label volume's values, and `kdskip info --labels`.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "kdskip/io.hpp"
#include "kdskip/labels.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::run_cli;

// The header ITK-SNAP writes (ColorLabelTable::SaveToFile), which the files
// below keep.
const std::string kItkSnapHeader =
    "################################################\n"
    "# ITK-SnAP Label Description File\n"
    "# File format:\n"
    "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
    "# Fields:\n"
    "#    IDX:   Zero-based index\n"
    "#    -R-:   Red color component (0..255)\n"
    "#    -G-:   Green color component (0..255)\n"
    "#    -B-:   Blue color component (0..255)\n"
    "#    -A-:   Label transparency (0.00 .. 1.00)\n"
    "#    VIS:   Label visibility (0 or 1)\n"
    "#    IDX:   Label mesh visibility (0 or 1)\n"
    "#  LABEL:   Label description\n"
    "################################################\n";

// The start of DKT/DKT31.txt of github.com/cookpa/ITK-SNAP_Label_Definitions,
// as it is (tab-separated id 0, space-separated entries, ITK-SNAP's header).
const std::string kItkSnapDkt = kItkSnapHeader +
    "0\t0\t0\t0\t0\t0\t0\t\"Clear label\"\n"
    "1002    125     100     160     1       1       1       \"lh.caudalanteriorcingulate\"\n"
    "1003    100     25      0       1       1       1       \"lh.caudalmiddlefrontal\"\n"
    "1005    220     20      100     1       1       1       \"lh.cuneus\"\n"
    "1006    220     20      10      1       1       1       \"lh.entorhinal\"\n"
    "1007    180     220     140     1       1       1       \"lh.fusiform\"\n"
    "1008    220     60      220     1       1       1       \"lh.inferiorparietal\"\n"
    "1009    180     40      120     1       1       1       \"lh.inferiortemporal\"\n"
    "1010    140     20      140     1       1       1       \"lh.isthmuscingulate\"\n"
    "1011    20      30      140     1       1       1       \"lh.lateraloccipital\"\n"
    "1012    35      75      50      1       1       1       \"lh.lateralorbitofrontal\"\n"
    "2002    125     100     160     1       1       1       \"rh.caudalanteriorcingulate\"\n"
    "2003    100     25      0       1       1       1       \"rh.caudalmiddlefrontal\"\n"
    "2005    220     20      100     1       1       1       \"rh.cuneus\"\n";

// As ITK-SNAP's ColorLabelTable::SaveToFile writes (setw columns, a
// fractional alpha, hidden labels, names with blanks), as quoted in the
// nilabels project's descriptor module, with two entries edited to show a
// translucent and a hidden label.
const std::string kItkSnapSaved = kItkSnapHeader +
    "    0     0    0    0        0  0  0    \"background\"\n"
    "    1   255    0    0        1  1  1    \"label one\"\n"
    "    2   204    0    0     0.35  1  1    \"label two\"\n"
    "    3    51   51  255        1  0  1    \"label three\"\r\n"
    "    4   102  102  255        1  1  1    \"label four\"\n";

// The start of FreeSurferColorLUT.txt (revision 1.105) as FreeSurfer ships
// it: its header, a removed-ids comment, an id out of order, blank lines
// and a section header.
const std::string kFreeSurferLut =
    "\n"
    "#$Id: FreeSurferColorLUT.txt,v 1.105 2015/07/29 18:23:03 greve Exp $\n"
    "\n"
    "#No. Label Name:                            R   G   B   A\n"
    "\n"
    "0   Unknown                                 0   0   0   0\n"
    "1   Left-Cerebral-Exterior                  70  130 180 0\n"
    "2   Left-Cerebral-White-Matter              245 245 245 0\n"
    "3   Left-Cerebral-Cortex                    205 62  78  0\n"
    "4   Left-Lateral-Ventricle                  120 18  134 0\n"
    "5   Left-Inf-Lat-Vent                       196 58  250 0\n"
    "6   Left-Cerebellum-Exterior                0   148 0   0\n"
    "7   Left-Cerebellum-White-Matter            220 248 164 0\n"
    "8   Left-Cerebellum-Cortex                  230 148 34  0\n"
    "9   Left-Thalamus                           0   118 14  0\n"
    "10  Left-Thalamus-Proper*                   0   118 14  0\n"
    "11  Left-Caudate                            122 186 220 0\n"
    "12  Left-Putamen                            236 13  176 0\n"
    "13  Left-Pallidum                           12  48  255 0\n"
    "14  3rd-Ventricle                           204 182 142 0\n"
    "15  4th-Ventricle                           42  204 164 0\n"
    "16  Brain-Stem                              119 159 176 0\n"
    "17  Left-Hippocampus                        220 216 20  0\n"
    "18  Left-Amygdala                           103 255 255 0\n"
    "72  5th-Ventricle                           120 190 150 0\n"
    "73  Left-Interior                           122 135 50  0\n"
    "74  Right-Interior                          122 135 50  0\n"
    "# 75/76 removed. duplicates of 4/43\n"
    "77  WM-hypointensities                      200 70  255 0\n"
    "78  Left-WM-hypointensities                 255 148 10  0\n"
    "85  Optic-Chiasm                            234 169 30  0\n"
    "192 Corpus_Callosum                         250 255 50  0\n"
    "\n"
    "86  Left_future_WMSA                        200 120  255 0\n"
    "87  Right_future_WMSA                       200 121  255 0\n"
    "\n"
    "# Label names and colors for Brainstem consituents\n"
    "# No.  Label Name:                          R   G   B   A\n"
    "170 brainstem                               119 159 176 0\n"
    "171 DCG                                     119 0   176 0\n"
    "177 Vermis-White-Matter                     119  50 176 0\n"
    "179 Floculus                                 19 100 176 0\n";

// ---------------------------------------------------------------- plain readers (the references)

std::vector<std::string> entry_lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        std::istringstream words(line);
        std::string first;
        if (words >> first && first[0] != '#') out.push_back(line);
    }
    return out;
}

std::map<std::int64_t, Label> reference_itksnap(const std::string& text) {
    std::map<std::int64_t, Label> out;
    for (const std::string& line : entry_lines(text)) {
        std::istringstream in(line);
        Label l;
        int r, g, b, vis, mesh;
        in >> l.id >> r >> g >> b >> l.opacity >> vis >> mesh;
        const auto open = line.find('"'), close = line.rfind('"');
        l.name = line.substr(open + 1, close - open - 1);
        l.color = {r / 255.0, g / 255.0, b / 255.0};
        l.visible = vis == 1 && l.id != 0;
        out[l.id] = l;
    }
    return out;
}

std::map<std::int64_t, Label> reference_freesurfer(const std::string& text) {
    std::map<std::int64_t, Label> out;
    for (const std::string& line : entry_lines(text)) {
        std::istringstream in(line);
        Label l;
        int r, g, b, transparency;
        in >> l.id >> l.name >> r >> g >> b >> transparency;
        l.color = {r / 255.0, g / 255.0, b / 255.0};
        l.opacity = (255 - transparency) / 255.0;
        l.visible = l.id != 0;
        out[l.id] = l;
    }
    return out;
}

void expect_same(const LabelTable& table, const std::map<std::int64_t, Label>& expected) {
    ASSERT_EQ(table.size(), expected.size());
    auto it = expected.begin();
    for (const Label& l : table.labels()) {
        const Label& e = (it++)->second;
        EXPECT_EQ(l.id, e.id);
        EXPECT_EQ(l.name, e.name) << l.id;
        EXPECT_EQ(l.color, e.color) << l.id;
        EXPECT_EQ(l.opacity, e.opacity) << l.id;
        EXPECT_EQ(l.visible, e.visible) << l.id;
    }
}

TEST(Labels, ItkSnapExcerptsReadAsItkSnapReadsThem) {
    expect_same(LabelTable::parse_itksnap(kItkSnapDkt), reference_itksnap(kItkSnapDkt));
    expect_same(LabelTable::parse_itksnap(kItkSnapSaved), reference_itksnap(kItkSnapSaved));
    const LabelTable saved = LabelTable::parse_itksnap(kItkSnapSaved);
    EXPECT_EQ(saved.visible_ids(), (std::vector<std::int64_t>{1, 2, 4}));  // 0 clear, 3 hidden
}

TEST(Labels, FreeSurferExcerptReadsAsFreeSurferReadsIt) {
    const LabelTable lut = LabelTable::parse_freesurfer(kFreeSurferLut);
    expect_same(lut, reference_freesurfer(kFreeSurferLut));
    EXPECT_EQ(lut.find(0)->visible, false);
}

TEST(Labels, FreeSurferTransparencyColumnAndTissueType) {
    const LabelTable t = LabelTable::parse_freesurfer("1 a 1 2 3 0\n2 b 1 2 3 255 4\n3 c 1 2 3 51\n");
    EXPECT_EQ(t.find(1)->opacity, 1.0);
    EXPECT_EQ(t.find(2)->opacity, 0.0);
    EXPECT_EQ(t.find(3)->opacity, 204.0 / 255);
    EXPECT_EQ(t.visible_ids(), (std::vector<std::int64_t>{1, 3}));  // opacity 0 shows nothing
}

TEST(Labels, ParseTellsTheFormatsApart) {
    expect_same(LabelTable::parse(kItkSnapDkt), reference_itksnap(kItkSnapDkt));
    expect_same(LabelTable::parse(kFreeSurferLut), reference_freesurfer(kFreeSurferLut));
    const LabelTable json = LabelTable::parse(LabelTable::parse_freesurfer(kFreeSurferLut).to_json());
    expect_same(json, reference_freesurfer(kFreeSurferLut));
    // A UTF-8 byte order mark (as Windows editors save) is not part of the first line.
    const std::string bom = "\xEF\xBB\xBF";
    expect_same(LabelTable::parse(bom + "1 a 1 2 3 0\n"), reference_freesurfer("1 a 1 2 3 0\n"));
    expect_same(LabelTable::parse(bom + kItkSnapDkt), reference_itksnap(kItkSnapDkt));
    expect_same(LabelTable::parse(bom + LabelTable::parse_itksnap(kItkSnapDkt).to_json()), reference_itksnap(kItkSnapDkt));
}

// ---------------------------------------------------------------- bad input

struct Bad {
    const char* format;  // "json", "itksnap", "freesurfer", "any"
    std::string text;
    const char* expected;  // in the message, after "SOURCE: "
};

LabelTable parse_as(const std::string& format, const std::string& text) {
    if (format == "json") return LabelTable::parse_json(text, "t.lut");
    if (format == "itksnap") return LabelTable::parse_itksnap(text, "t.lut");
    if (format == "freesurfer") return LabelTable::parse_freesurfer(text, "t.lut");
    return LabelTable::parse(text, "t.lut");
}

TEST(Labels, BadInputIsOneLineErrorNamingFileAndLine) {
    const std::vector<Bad> cases = {
        {"itksnap", "1 300 0 0 1 1 1 \"x\"\n", "line 1: -R- 300 is outside 0..255"},
        {"itksnap", "# c\n1 0 0 0 1.5 1 1 \"x\"\n", "line 2: -A- \"1.5\" is outside 0..1"},
        {"itksnap", "1 0 0 0 nan 1 1 \"x\"\n", "line 1: -A- \"nan\" is not a number"},
        {"itksnap", "1.5 0 0 0 1 1 1 \"x\"\n", "line 1: IDX \"1.5\" is not an integer"},
        {"itksnap", "-1 0 0 0 1 1 1 \"x\"\n", "line 1: IDX -1 is outside 0..65535"},
        {"itksnap", "1 0 0 0 1 2 1 \"x\"\n", "line 1: VIS 2 is outside 0..1"},
        {"itksnap", "1 0 0 0 1 1 1 x\n", "line 1: expected the label in double quotes after MSH"},
        {"itksnap", "1 0 0 0 1 1 1 \"x\n", "line 1: the label \"\"x\" has no closing quote"},
        {"itksnap", "1 0 0 0 1 1 1 \"x\" y\n", "line 1: text after the quoted label"},
        {"itksnap", "1 0 0\n", "line 1: no -B-; expected IDX -R- -G- -B- -A-- VIS MSH \"LABEL\""},
        {"itksnap", "1 0 0 0 1 1 1 \"a\"\n2 0 0 0 1 1 1 \"b\"\n1 0 0 0 1 1 1 \"c\"\n", "line 3: id 1 repeats line 1"},
        {"itksnap", "99999999999999999999 0 0 0 1 1 1 \"x\"\n", "line 1: IDX \"99999999999999999999\" is not an integer"},
        {"freesurfer", "5 Foo 1 2 3\n", "line 1: no A; expected No. Label-Name R G B A"},
        {"freesurfer", "5 Foo 1 2 3 0 7 9\n", "line 1: more columns than No. Label-Name R G B A and a tissue type"},
        {"freesurfer", "5 Foo 1 2 3 0 x\n", "line 1: tissue type \"x\" is not an integer"},
        {"freesurfer", "x Foo 1 2 3 0\n", "line 1: No. \"x\" is not an integer"},
        {"freesurfer", "-3 Foo 1 2 3 0\n", "line 1: No. -3 is outside 0..2147483647"},
        {"freesurfer", "3 Foo 1 2 3 256\n", "line 1: A 256 is outside 0..255"},
        {"freesurfer", "3 Foo 1 2 3 0\n\n3 Bar 1 2 3 0\n", "line 3: id 3 repeats line 1"},
        {"freesurfer", "# only a comment\n\n", "holds no labels"},
        {"any", "", "holds no labels"},
        {"any", "1 a \x01\x02\x03 0 0 0\n", "line 1: binary data (byte 0x01), not a label table"},
        {"any", std::string("\x7f" "ELF\x02\x01\x01", 7), "line 1: binary data (byte 0x7f)"},
        {"json", "{\"labels\": [{\"id\": 1.5}]}", "labels[0]: \"id\" \"1.5\" is not an integer"},
        {"json", "{\"labels\": [{\"id\": 1, \"color\": [0, 2, 0]}]}", "labels[0]: colour component 2 of id 1 is outside [0, 1]"},
        {"json", "{\"labels\": [{\"id\": 1, \"color\": [0, 0]}]}", "labels[0]: \"color\" is not an array of 3 numbers"},
        {"json", "{\"labels\": [{\"id\": 1, \"opacity\": -0.5}]}", "labels[0]: opacity -0.5 of id 1 is outside [0, 1]"},
        {"json", "{\"labels\": [{\"id\": 1, \"opacity\": NaN}]}", "malformed JSON"},
        {"json", "{\"labels\": [{\"id\": 1, \"colour\": [0, 0, 0]}]}", "labels[0]: unknown key \"colour\""},
        {"json", "{\"labels\": [{\"id\": 3}, {\"id\": 3}]}", "labels[1]: id 3 repeats labels[0]"},
        {"json", "{\"labels\": [{\"id\": 1099511627776}]}", "labels[0]: id 1099511627776 is outside the 32-bit"},
        {"json", "{\"labels\": [{\"id\": 18446744073709551615}]}", "labels[0]: id 18446744073709551615 is outside"},
        {"json", "{\"labels\": [{\"id\": 1, \"visible\": 1}]}", "labels[0]: \"visible\" is not true or false"},
        {"json", "{\"labels\": []}", "holds no labels"},
        {"json", "{\"labels\": {}}", "\"labels\" is not an array"},
        {"json", "{\"labels\": [], \"x\": 1}", "unknown key \"x\""},
        {"json", "[1, 2]", "expected a JSON object {\"labels\": [...]}"},
        {"json", std::string(100, '[') + std::string(100, ']'), "nested deeper than 64 levels; a label table needs 3"},
        {"json", std::string("{\"labels\": [{\"id\": 1}]}") + '\0' + "junk", "a NUL byte at offset 23"},
    };
    for (const Bad& c : cases) {
        try {
            parse_as(c.format, c.text);
            ADD_FAILURE() << c.format << " accepted: " << c.text;
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(e.code(), ErrorCode::Format) << what;
            EXPECT_EQ(what.rfind("t.lut: ", 0), 0u) << what;
            EXPECT_NE(what.find(c.expected), std::string::npos) << c.format << ": " << what << "\n  expected: " << c.expected;
            EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        }
    }
}

TEST(Labels, RandomBytesNeverCrashTheParsers) {
    std::mt19937 rng(7);
    const std::string seeds[] = {kItkSnapSaved, kFreeSurferLut, LabelTable::parse(kItkSnapDkt).to_json()};
    for (int i = 0; i < 300; ++i) {
        std::string text = seeds[i % 3];
        for (int k = 0; k < 1 + i % 5; ++k) text[rng() % text.size()] = char(rng());  // a few bytes changed
        for (const char* format : {"json", "itksnap", "freesurfer", "any"}) {
            try {
                const LabelTable t = parse_as(format, text);
                for (const Label& l : t.labels()) EXPECT_TRUE(l.opacity >= 0 && l.opacity <= 1);
            } catch (const Error& e) {
                EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
            }
        }
    }
}

class LabelFiles : public testing::TempDirTest {};

TEST_F(LabelFiles, LoadReadsEachFormatAndRefusesEmptyHugeAndMissingFiles) {
    expect_same(LabelTable::load(write("dkt.txt", kItkSnapDkt)), reference_itksnap(kItkSnapDkt));
    expect_same(LabelTable::load(write("FreeSurferColorLUT.txt", kFreeSurferLut)), reference_freesurfer(kFreeSurferLut));
    // A .json name is JSON whatever it holds.
    try {
        LabelTable::load(write("lut.json", kFreeSurferLut));
        ADD_FAILURE() << "a FreeSurfer table named .json was read";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("lut.json: malformed JSON"), std::string::npos) << e.what();
    }
    const auto expect_error = [](const std::string& path, ErrorCode code, const std::string& text) {
        try {
            LabelTable::load(path);
            ADD_FAILURE() << path << " was read";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), code) << e.what();
            EXPECT_EQ(std::string(e.what()), path + ": " + text);
        }
    };
    expect_error(write("empty.txt", " \n\t\n"), ErrorCode::Format, "empty file");
    expect_error((dir_ / "missing.txt").string(), ErrorCode::NotFound, "no such file");
    expect_error(dir_.string(), ErrorCode::Io, "is a directory, not a label table");
    const std::string huge = write("huge.txt", "");
    std::filesystem::resize_file(huge, std::uintmax_t{65} << 20);  // sparse: nothing is written
    expect_error(huge, ErrorCode::Format, "too large for a label table");
}

TEST_F(LabelFiles, JsonRoundTripIsExactAndSavingNeverOverwritesUnasked) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> unit(0, 1);
    for (int round = 0; round < 20; ++round) {
        std::vector<Label> labels;
        std::set<std::int64_t> ids;
        while (ids.size() < 1 + std::size_t(round) * 3) ids.insert(std::int64_t(rng() % 4000) - 2000);
        ids.insert(round % 2 ? kMaxLabelId : kMinLabelId);
        for (std::int64_t id : ids)
            labels.push_back({id, "n\"a\\me \xc3\xa9 \n" + std::to_string(id), {unit(rng), unit(rng), 1.0}, unit(rng),
                              rng() % 2 == 0});
        const LabelTable table(labels);
        const LabelTable back = LabelTable::parse_json(table.to_json());
        std::map<std::int64_t, Label> expected;
        for (const Label& l : labels) expected[l.id] = l;
        expect_same(back, expected);
    }
    const LabelTable table = LabelTable::parse_freesurfer(kFreeSurferLut);
    const auto path = dir_ / "labels.json";
    table.save_json(path);
    expect_same(LabelTable::load(path), reference_freesurfer(kFreeSurferLut));
    EXPECT_THROW(LabelTable::for_ids({1}).save_json(path), Error);  // exists: not without overwrite
    expect_same(LabelTable::load(path), reference_freesurfer(kFreeSurferLut));
    LabelTable::for_ids({1}).save_json(path, true);
    EXPECT_EQ(LabelTable::load(path).size(), 1u);
}

// ---------------------------------------------------------------- the table

TEST(Labels, DefaultTableColoursEachIdDistinctlyAndHidesBackground) {
    const LabelTable t = LabelTable::for_ids({7, 0, 3, 3, 1});
    ASSERT_EQ(t.size(), 4u);
    EXPECT_EQ(t.visible_ids(), (std::vector<std::int64_t>{1, 3, 7}));
    EXPECT_FALSE(t.find(0)->visible);
    for (const Label& l : t.labels()) EXPECT_EQ(l.color, LabelTable::default_label(l.id).color);  // by id alone
    // Consecutive ids (often neighbouring structures) are far apart, and no
    // two of the first 200 ids share a colour.
    std::set<std::array<double, 3>> seen;
    for (std::int64_t id = 1; id <= 200; ++id) {
        const auto a = LabelTable::default_label(id).color, b = LabelTable::default_label(id + 1).color;
        for (double c : a) EXPECT_TRUE(c >= 0 && c <= 1);
        const double distance = std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        EXPECT_GT(distance, 0.2) << id;
        EXPECT_TRUE(seen.insert(a).second) << "id " << id << " repeats a colour";
    }
}

TEST(Labels, EditsCompletionAndErrors) {
    LabelTable t = LabelTable::parse_itksnap(kItkSnapSaved);
    t.set_opacity(1, 0.25);
    t.set_color(4, {0.5, 0.25, 1});
    t.set_visible(3, true);
    EXPECT_EQ(t.find(1)->opacity, 0.25);
    EXPECT_EQ(t.find(4)->color, (std::array<double, 3>{0.5, 0.25, 1}));
    EXPECT_EQ(t.visible_ids(), (std::vector<std::int64_t>{1, 2, 3, 4}));
    t.show_only({2, 4, 99});
    EXPECT_EQ(t.visible_ids(), (std::vector<std::int64_t>{2, 4}));
    EXPECT_THROW(t.set_visible(99, true), Error);
    EXPECT_THROW(t.set_opacity(1, 1.5), Error);
    EXPECT_THROW(t.set_color(1, {0, std::nan(""), 0}), Error);
    EXPECT_THROW(LabelTable({{1, "a"}, {1, "b"}}), Error);
    EXPECT_THROW(LabelTable({{kMaxLabelId + 1, "a"}}), Error);

    const LabelTable c = t.completed({0, 4, 9, 9, 12});
    EXPECT_EQ(c.size(), t.size() + 2);
    EXPECT_EQ(c.find(4)->color, t.find(4)->color);  // the table's entries as they were
    EXPECT_EQ(c.find(9)->color, LabelTable::default_label(9).color);
    EXPECT_TRUE(c.find(12)->visible);
    EXPECT_EQ(c.visible_ids(), (std::vector<std::int64_t>{2, 4, 9, 12}));
}

// A random table over ids in [-50, 250] and the 32-bit extremes: some
// hidden, some with opacity 0, runs of consecutive ids.
LabelTable random_table(std::mt19937& rng) {
    std::uniform_real_distribution<double> unit(0, 1);
    std::vector<Label> labels;
    for (std::int64_t id = -50; id <= 250; ++id)
        if (rng() % 3 == 0) {
            const double opacity = rng() % 5 == 0 ? 0.0 : rng() % 4 == 0 ? 1.0 : unit(rng);
            labels.push_back({id, "l", {unit(rng), unit(rng), unit(rng)}, opacity, rng() % 4 != 0});
        }
    labels.push_back({kMinLabelId, "min", {0, 1, 0}, 0.5, true});
    labels.push_back({kMaxLabelId, "max", {1, 0, 0}, 1, true});
    return LabelTable(labels);
}

double expected_alpha(const LabelTable& t, std::int64_t id) {
    const Label* l = t.find(id);
    return l && l->visible ? l->opacity : 0;
}

TEST(Labels, TransferFunctionIsTheTableAtEveryInteger) {
    std::mt19937 rng(11);
    for (int round = 0; round < 30; ++round) {
        const LabelTable table = random_table(rng);
        const TransferFunction tf = table.transfer_function();
        std::vector<std::int64_t> ids;
        for (std::int64_t id = -60; id <= 260; ++id) ids.push_back(id);
        for (std::int64_t id : {kMinLabelId, kMinLabelId + 1, kMaxLabelId - 1, kMaxLabelId}) ids.push_back(id);
        for (std::int64_t id : ids) {
            const double x = double(id), a = expected_alpha(table, id);
            EXPECT_EQ(tf.alpha(x), a) << id;
            EXPECT_EQ(tf.visible_at(x), a > 0) << id;
            EXPECT_EQ(tf.visible_in(x - 0.4, x + 0.4), a > 0) << id;
            EXPECT_FALSE(tf.visible_in(x + 0.5, x + 0.5)) << id;  // half-way to the next id
            if (a > 0) {
                EXPECT_EQ(tf.color(x), table.find(id)->color) << id;
            }
        }
        // The visible set is exactly (id - 0.5, id + 0.5) for the shown ids.
        const auto shown = table.visible_ids();
        ASSERT_EQ(tf.visible().size(), shown.size());
        for (std::size_t i = 0; i < shown.size(); ++i) {
            const Interval& v = tf.visible()[i];
            EXPECT_EQ(v.lo, double(shown[i]) - 0.5);
            EXPECT_EQ(v.hi, double(shown[i]) + 0.5);
            EXPECT_FALSE(v.lo_closed || v.hi_closed);
        }
        EXPECT_EQ(tf.name(), "labels: " + std::to_string(shown.size()) + " of " + std::to_string(table.size()) + " visible");
    }
}

TEST(Labels, VisibleSetHashFollowsVisibilityNotColour) {
    std::mt19937 rng(5);
    LabelTable table = random_table(rng);
    const std::uint64_t before = table.transfer_function().visible_set_hash();
    const std::int64_t id = table.visible_ids().at(3);
    table.set_color(id, {0.1, 0.2, 0.3});
    table.set_opacity(id, 0.75);
    EXPECT_EQ(table.transfer_function().visible_set_hash(), before);
    table.set_visible(id, false);
    EXPECT_NE(table.transfer_function().visible_set_hash(), before);
    table.set_visible(id, true);
    EXPECT_EQ(table.transfer_function().visible_set_hash(), before);
    table.set_opacity(id, 0);
    EXPECT_NE(table.transfer_function().visible_set_hash(), before);
}

TEST(Labels, TransferFunctionOfThePresentIdsOnly) {
    // A FreeSurfer-sized table (15000 entries), a volume's few dozen ids.
    std::string lut;
    for (int id = 0; id < 15000; ++id)
        lut += std::to_string(id) + " Structure-" + std::to_string(id) + " " + std::to_string(id % 256) + " 10 20 " +
               std::to_string(id % 7 == 0 ? 255 : 0) + "\n";
    const auto start = std::chrono::steady_clock::now();
    const LabelTable table = LabelTable::parse_freesurfer(lut);
    std::vector<std::int64_t> present;
    for (std::int64_t id = 0; id < 20000; id += 397) present.push_back(id);  // some beyond the table
    const TransferFunction tf = table.transfer_function(&present);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::size_t shown = 0;
    for (std::int64_t id = -1; id < 20001; ++id) {
        const bool in_present = std::binary_search(present.begin(), present.end(), id);
        const double a = in_present ? expected_alpha(table, id) : 0;
        ASSERT_EQ(tf.alpha(double(id)), a) << id;
        shown += a > 0;
    }
    EXPECT_EQ(tf.visible().size(), shown);
    EXPECT_EQ(tf.opacity_points().size(), 3 * shown);  // only the present ids are in the TF
    EXPECT_EQ(tf.name(), "labels: " + std::to_string(shown) + " of " + std::to_string(present.size()) + " visible");
    RecordProperty("parse_and_tf_ms", std::to_string(ms));
}

// ---------------------------------------------------------------- counts

// A volume of `type` made of runs of random lengths, values from a few
// labels and the type's extremes.
Volume random_label_volume(ScalarType type, const Dims& dims, std::mt19937& rng) {
    Volume v = Volume::zeros(dims, type);
    dispatch_scalar(type, [&](auto t) {
        using T = decltype(t);
        if constexpr (!std::is_floating_point_v<T>) {
            T* p = v.mutable_as<T>();
            const T values[] = {0, 1, 2, 7, 42, std::numeric_limits<T>::min(), std::numeric_limits<T>::max(), T(100)};
            for (std::int64_t i = 0; i < v.voxel_count();) {
                const T value = rng() % 5 == 0 ? T(rng()) : values[rng() % 8];
                const std::int64_t run = 1 + rng() % 600;
                for (std::int64_t k = 0; k < run && i < v.voxel_count(); ++k) p[i++] = value;
            }
        }
    });
    return v;
}

void expect_counts_match_brute_force(const Volume& v) {
    std::map<std::int64_t, std::int64_t> expected;
    const Dims& dims = v.dims();
    for (std::int64_t z = 0; z < dims[2]; ++z)
        for (std::int64_t y = 0; y < dims[1]; ++y)
            for (std::int64_t x = 0; x < dims[0]; ++x) ++expected[std::int64_t(v.value(x, y, z))];
    for (int threads : {1, 3}) {
        const auto counts = label_counts(v, threads);
        ASSERT_EQ(counts.size(), expected.size()) << scalar_name(v.type());
        auto it = expected.begin();
        for (const LabelCount& c : counts) {
            EXPECT_EQ(c.id, it->first) << scalar_name(v.type());
            EXPECT_EQ(c.voxels, it->second) << scalar_name(v.type()) << " id " << c.id;
            ++it;
        }
    }
}

TEST(Labels, CountsEqualABruteForceCountForEveryIntegerType) {
    std::mt19937 rng(17);
    const Dims dims{150, 120, 130};  // 2.3 M voxels: several blocks, so the merge is exercised
    for (ScalarType type : {ScalarType::UInt8, ScalarType::Int8, ScalarType::UInt16, ScalarType::Int16, ScalarType::Int32})
        expect_counts_match_brute_force(random_label_volume(type, dims, rng));  // int32: all 32 bits, by runs
    // int32 values over a narrow range (an atlas's ids): by histogram.
    Volume narrow = random_label_volume(ScalarType::Int32, dims, rng);
    std::int32_t* p = narrow.mutable_as<std::int32_t>();
    for (std::int64_t i = 0; i < narrow.voxel_count(); ++i) p[i] = -700 + std::int32_t(std::uint32_t(p[i]) % 20000);
    expect_counts_match_brute_force(narrow);
}

TEST(Labels, CountsRefuseFloatVolumes) {
    for (ScalarType type : {ScalarType::Float32, ScalarType::Float64}) {
        try {
            label_counts(Volume::zeros({2, 2, 2}, type), 1);
            ADD_FAILURE() << scalar_name(type) << " counted";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()), "labels need an integer volume (this one is " + std::string(scalar_name(type)) + ")");
        }
    }
}

// ---------------------------------------------------------------- kdskip info --labels

class InfoLabels : public testing::TempDirTest {
protected:
    // A uint16 label volume of ids {0, 2, 5, 1003, 4000}, written as raw.
    std::string label_volume() {
        std::mt19937 rng(23);
        Volume v = Volume::zeros({20, 16, 12}, ScalarType::UInt16);
        std::uint16_t* p = v.mutable_as<std::uint16_t>();
        const std::uint16_t ids[] = {0, 0, 0, 2, 5, 1003, 4000};
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) p[i] = ids[rng() % 7];
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) ++expected_[p[i]];
        const auto path = dir_ / "labels_20x16x12_uint16.raw";
        save_raw(v, path);
        return path.string();
    }
    std::map<std::int64_t, std::int64_t> expected_;
};

TEST_F(InfoLabels, TextListsEveryLabelWithCountsNamesAndWhatIsMissing) {
    const std::string volume = label_volume();
    const std::string table = write("dkt.txt", kItkSnapDkt);
    const auto r = run_cli("info " + volume + " --labels " + table);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
    std::istringstream out(r.out);
    std::map<std::int64_t, std::string> rows;  // id -> the rest of its row
    for (std::string l; std::getline(out, l);) {
        std::istringstream words(l);
        std::int64_t id;
        if (words >> id && l.find('%') != std::string::npos) rows[id] = l;
    }
    ASSERT_EQ(rows.size(), expected_.size()) << r.out;
    const std::int64_t total = 20 * 16 * 12;
    const LabelTable dkt = LabelTable::parse_itksnap(kItkSnapDkt);
    for (const auto& [id, voxels] : expected_) {
        std::istringstream row(rows[id]);
        std::int64_t shown_id, shown_voxels;
        double share;
        row >> shown_id >> shown_voxels >> share;
        EXPECT_EQ(shown_voxels, voxels) << rows[id];
        EXPECT_NEAR(share, 100.0 * double(voxels) / total, 0.005) << rows[id];
        const Label* l = dkt.find(id);
        EXPECT_NE(rows[id].find(l ? l->name : "(not in the table)"), std::string::npos) << rows[id];
    }
    EXPECT_NE(rows[1003].find(" yes "), std::string::npos) << rows[1003];
    EXPECT_NE(rows[1003].find("#64"), std::string::npos) << rows[1003];  // 100 25 0 is #641900
    EXPECT_NE(r.out.find("5 labels present (ids 0 .. 4000); table " + table +
                         ": 14 entries, 2 of them present, 3 ids present not in it"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("12 table ids absent from the volume: 1002 1005 1006"), std::string::npos) << r.out;
}

TEST_F(InfoLabels, JsonHoldsTheCountsAndTheTable) {
    const std::string volume = label_volume();
    const std::string table = write("lut.txt", kFreeSurferLut);
    const auto r = run_cli("info " + volume + " --labels " + table + " --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["type"], "uint16");
    ASSERT_EQ(j["labels"].size(), expected_.size());
    const LabelTable lut = LabelTable::parse_freesurfer(kFreeSurferLut);
    for (const auto& e : j["labels"]) {
        const std::int64_t id = e["id"];
        EXPECT_EQ(e["voxels"], expected_.at(id));
        EXPECT_EQ(e["in_table"], lut.find(id) != nullptr);
        if (const Label* l = lut.find(id)) {
            EXPECT_EQ(e["name"], l->name);
            EXPECT_EQ(e["visible"], l->visible);
        }
    }
    std::vector<std::int64_t> absent;
    for (const Label& l : lut.labels())
        if (!expected_.count(l.id)) absent.push_back(l.id);
    EXPECT_EQ(j["absent_from_volume"], nlohmann::json(absent));
    // Without a table: counts only.
    const auto plain = run_cli("info " + volume + " --labels --json");
    ASSERT_EQ(plain.status, 0) << plain.err;
    const auto p = nlohmann::json::parse(plain.out);
    EXPECT_TRUE(p["table"].is_null());
    EXPECT_EQ(p["labels"].size(), expected_.size());
    EXPECT_FALSE(p["labels"][0].contains("name"));
}

TEST_F(InfoLabels, FloatVolumesAndBadTablesAreOneLineErrors) {
    const auto path = dir_ / "f_4x4x4_float32.raw";
    save_raw(Volume::zeros({4, 4, 4}, ScalarType::Float32), path);
    const auto f = run_cli("info " + path.string() + " --labels");
    EXPECT_EQ(f.status, 2);
    EXPECT_EQ(f.out, "");
    EXPECT_NE(f.err.find("labels need an integer volume (this one is float32)"), std::string::npos) << f.err;
    const std::string volume = label_volume();
    const auto bad = run_cli("info " + volume + " --labels " + write("bad.txt", "1 a 1 2 3 300\n"));
    EXPECT_EQ(bad.status, 2);
    EXPECT_EQ(bad.out, "");
    EXPECT_NE(bad.err.find("bad.txt: line 1: A 300 is outside 0..255"), std::string::npos) << bad.err;
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    const auto empty = run_cli("info " + volume + " --labels ''");  // refused, not the default table
    EXPECT_EQ(empty.status, 2);
    EXPECT_NE(empty.err.find("--labels: an empty value"), std::string::npos) << empty.err;
}

}  // namespace
}  // namespace kdskip
