// SPDX-License-Identifier: Apache-2.0
#include "tools/chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "kdskip/error.hpp"
#include "tools/png.hpp"

// A C header of static functions (Debian: libstb-dev); it takes char*, not
// const char*, hence the copies below.
#include <stb/stb_easy_font.h>

namespace kdskip::chart {

namespace {

struct Rgb {
    std::uint8_t r, g, b;
};

constexpr Rgb kBlack{30, 30, 30}, kGrid{225, 225, 225}, kAxis{90, 90, 90};
// Segment colours, bottom first (Tableau 10): the paper's index / split
// contrast is blue / orange, classify gets a neutral grey below them.
constexpr Rgb kPalette[] = {{160, 166, 175}, {78, 121, 167}, {242, 142, 43}, {89, 161, 79},
                            {225, 87, 89},   {118, 183, 178}, {237, 201, 72}, {176, 122, 161}};

// Layout in pixels.
constexpr int kLeft = 64, kRight = 16, kTop = 62, kPlotHeight = 240, kBottom = 52;
constexpr int kBarGap = 6, kGroupGap = 22, kMinBar = 22;

// Texts are cut to this many characters ("..." at the end): a label is a
// few words, and the canvas (and stb's vertex buffer, 1.5 KiB a character)
// is sized from them.
constexpr std::size_t kMaxTextChars = 160;
// The widest canvas drawn (about 700 bars); a wider chart is refused.
constexpr std::int64_t kMaxWidth = 16384;

// stb_easy_font has glyphs for printable ASCII only and indexes its tables
// by the character: anything else becomes '?'.
std::string printable(const std::string& s) {
    std::string out = s.size() > kMaxTextChars ? s.substr(0, kMaxTextChars - 3) + "..." : s;
    for (char& c : out)
        if (c != '\n' && (c < 32 || c > 126)) c = '?';
    return out;
}

class Canvas {
public:
    Canvas(int w, int h) : img_{w, h, std::vector<std::uint8_t>(std::size_t(w) * std::size_t(h) * 4, 255)} {}

    void fill(int x0, int y0, int x1, int y1, Rgb c) {
        x0 = std::max(x0, 0), y0 = std::max(y0, 0);
        x1 = std::min(x1, img_.width), y1 = std::min(y1, img_.height);
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                std::uint8_t* p = &img_.rgba[(std::size_t(y) * std::size_t(img_.width) + std::size_t(x)) * 4];
                p[0] = c.r, p[1] = c.g, p[2] = c.b, p[3] = 255;
            }
    }

    // Text with its top-left corner at (x, y), `scale` pixels per font unit;
    // vertical text reads bottom to top with (x, y) its bottom-left corner.
    void text(int x, int y, const std::string& s, Rgb c, int scale = 1, bool vertical = false) {
        std::string copy = printable(s);  // and stb wants a mutable char*
        std::vector<char> buf(copy.size() * 64 * 24 + 64);  // 64 bytes a quad; no glyph has 24 quads
        const int quads = stb_easy_font_print(0, 0, copy.data(), nullptr, buf.data(), int(buf.size()));
        struct Vertex {
            float x, y, z;
            unsigned char rgba[4];
        };
        const auto* v = reinterpret_cast<const Vertex*>(buf.data());
        for (int q = 0; q < quads; ++q) {
            // Quads are axis-aligned rectangles: corners 0 and 2 are opposite.
            const int qx0 = int(std::lround(std::min(v[4 * q].x, v[4 * q + 2].x) * float(scale)));
            const int qx1 = int(std::lround(std::max(v[4 * q].x, v[4 * q + 2].x) * float(scale)));
            const int qy0 = int(std::lround(std::min(v[4 * q].y, v[4 * q + 2].y) * float(scale)));
            const int qy1 = int(std::lround(std::max(v[4 * q].y, v[4 * q + 2].y) * float(scale)));
            if (vertical)  // rotate 90 degrees counter-clockwise about (x, y)
                fill(x + qy0, y - qx1, x + qy1, y - qx0, c);
            else
                fill(x + qx0, y + qy0, x + qx1, y + qy1, c);
        }
    }

    png::Pixels take() { return std::move(img_); }

private:
    png::Pixels img_;
};

int text_width(const std::string& s, int scale = 1) {
    std::string copy = printable(s);
    return stb_easy_font_width(copy.data()) * scale;
}
// The lines of a bar label, at most kMaxLines of them (room below the bars).
constexpr std::size_t kMaxLines = 4;
std::vector<std::string> lines(const std::string& s) {
    std::vector<std::string> out;
    std::size_t start = 0;
    for (std::size_t nl; out.size() + 1 < kMaxLines && (nl = s.find('\n', start)) != std::string::npos; start = nl + 1)
        out.push_back(s.substr(start, nl - start));
    out.push_back(s.substr(start, s.find('\n', start) - start));
    return out;
}

// A round tick step (1, 2 or 5 times a power of ten) giving about 5 ticks.
double tick_step(double max) {
    const double raw = max / 5;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0})
        if (m * mag >= raw) return m * mag;
    return 10 * mag;
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, v >= 1000 ? "%.0f" : "%.3g", v);  // no exponents on an axis
    return buf;
}

double bar_total(const Bar& b) {
    double t = 0;
    for (double s : b.segments) t += std::max(s, 0.0);
    return t;
}

}  // namespace

png::Pixels render(const StackedBars& chart) {
    // Widths first: bars as wide as their widest label line.
    int bar_w = kMinBar;
    double max = 0;
    for (const auto& g : chart.groups)
        for (const auto& b : g.bars) {
            for (const auto& line : lines(b.label)) bar_w = std::max(bar_w, text_width(line) + 4);
            max = std::max(max, bar_total(b));
        }
    std::vector<int> group_w;
    std::int64_t plot_w = kGroupGap, legend_w = 0;  // (64 bits: counted before the width is refused)
    for (const auto& g : chart.groups) {
        const std::int64_t bars = std::int64_t(g.bars.size()) * (bar_w + kBarGap) - kBarGap;
        group_w.push_back(int(std::min<std::int64_t>(std::max<std::int64_t>(bars, text_width(g.label)), kMaxWidth)));
        plot_w += group_w.back() + kGroupGap;
    }
    for (const auto& s : chart.series) legend_w += 14 + text_width(s) + 14;
    const std::int64_t wide = kLeft + std::max<std::int64_t>({plot_w, legend_w, text_width(chart.title, 2)}) + kRight;
    if (wide > kMaxWidth)
        throw Error("chart: " + std::to_string(chart.groups.size()) + " groups of bars and " +
                    std::to_string(chart.series.size()) + " series need " + std::to_string(wide) +
                    " pixels of width, more than " + std::to_string(kMaxWidth) + "; split it into several charts");
    const int width = int(wide);
    const int height = kTop + kPlotHeight + kBottom;
    Canvas c(width, height);

    c.text(kLeft, 8, chart.title, kBlack, 2);
    int lx = kLeft;
    for (std::size_t i = 0; i < chart.series.size(); ++i) {
        c.fill(lx, 36, lx + 10, 46, kPalette[i % std::size(kPalette)]);
        c.text(lx + 14, 37, chart.series[i], kBlack);
        lx += 14 + text_width(chart.series[i]) + 14;
    }

    // Axis: round ticks up to a round maximum.
    const double step = max > 0 ? tick_step(max) : 1;
    const double top = max > 0 ? std::ceil(max / step) * step : 1;
    const int y0 = kTop + kPlotHeight;  // pixel row of value 0
    auto y_of = [&](double v) { return y0 - int(std::lround(v / top * kPlotHeight)); };
    for (double t = 0; t <= top + step * 1e-9; t += step) {
        const int y = y_of(t);
        c.fill(kLeft, y, kLeft + plot_w, y + 1, kGrid);
        const std::string s = number(t);
        c.text(kLeft - 6 - text_width(s), y - 4, s, kAxis);
    }
    c.text(10, kTop + kPlotHeight / 2 + text_width(chart.y_label) / 2, chart.y_label, kAxis, 1, true);

    int gx = kLeft + kGroupGap;
    for (std::size_t gi = 0; gi < chart.groups.size(); ++gi) {
        const Group& g = chart.groups[gi];
        const int bars_w = int(g.bars.size()) * (bar_w + kBarGap) - kBarGap;
        int bx = gx + (group_w[gi] - bars_w) / 2;
        int label_lines = 1;
        for (const Bar& b : g.bars) {
            double acc = 0;
            for (std::size_t s = 0; s < b.segments.size(); ++s) {
                const double v = std::max(b.segments[s], 0.0);
                c.fill(bx, y_of(acc + v), bx + bar_w, y_of(acc), kPalette[s % std::size(kPalette)]);
                acc += v;
            }
            const std::string total = b.top.empty() ? number(acc) : b.top;
            c.text(bx + (bar_w - text_width(total)) / 2, y_of(acc) - 11, total, kBlack);
            int line_y = y0 + 5;
            for (const auto& line : lines(b.label)) {  // centred line by line
                c.text(bx + (bar_w - text_width(line)) / 2, line_y, line, kBlack);
                line_y += 11;
            }
            label_lines = std::max(label_lines, int(lines(b.label).size()));
            bx += bar_w + kBarGap;
        }
        const int label_y = y0 + 5 + 11 * std::min(label_lines, 3) + 8;
        c.text(gx + (group_w[gi] - text_width(g.label)) / 2, label_y, g.label, kAxis);
        gx += group_w[gi] + kGroupGap;
    }
    c.fill(kLeft, kTop, kLeft + 1, y0 + 1, kAxis);
    c.fill(kLeft, y0, kLeft + plot_w, y0 + 1, kAxis);
    return c.take();
}

void write_png(const StackedBars& chart, const std::filesystem::path& path, bool overwrite) {
    const png::Pixels img = render(chart);
    png::write_png(path, img.width, img.height, img.rgba.data(), overwrite);
}

}  // namespace kdskip::chart
