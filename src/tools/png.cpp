// SPDX-License-Identifier: Apache-2.0
#include "tools/png.hpp"

#include <png.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "kdskip/error.hpp"
#include "util/atomic_file.hpp"

namespace kdskip::png {

namespace {

// libpng reports errors through a callback that must not return: we throw
// (libpng is built to let C++ exceptions pass; no setjmp needed).
[[noreturn]] void on_error(png_structp png, png_const_charp message) {
    throw Error(ErrorCode::Io, *static_cast<const std::string*>(png_get_error_ptr(png)) + ": " + message);
}
void on_warning(png_structp, png_const_charp) {}

struct FileCloser {
    void operator()(FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<FILE, FileCloser>;

}  // namespace

void write_png(const std::filesystem::path& path, int width, int height, const std::uint8_t* rgba, bool overwrite) {
    const std::string name = path.string();
    if (width < 1 || height < 1) throw Error(name + ": cannot write an empty image");
    AtomicFile file(path, overwrite);  // refuses a target it may not replace, before any work
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, const_cast<std::string*>(&name), on_error,
                                              on_warning);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        throw Error(ErrorCode::OutOfMemory, name + ": out of memory in libpng");
    }
    try {
        // libpng's output goes through the AtomicFile (its errors are
        // kdskip::Errors, which pass through libpng like on_error's).
        png_set_write_fn(
            png, &file,
            [](png_structp p, png_bytep data, png_size_t size) {
                static_cast<AtomicFile*>(png_get_io_ptr(p))->write(data, size);
            },
            [](png_structp) {});
        png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
                     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
        png_write_info(png, info);
        for (int y = 0; y < height; ++y)
            png_write_row(png, rgba + std::size_t(y) * std::size_t(width) * 4);
        png_write_end(png, nullptr);
    } catch (...) {
        png_destroy_write_struct(&png, &info);
        throw;  // the AtomicFile removes its temporary file; the target is untouched
    }
    png_destroy_write_struct(&png, &info);
    file.commit();
}

Pixels read_png(const std::filesystem::path& path) {
    const std::string name = path.string();
    File f(std::fopen(name.c_str(), "rb"));
    if (!f) throw Error(ErrorCode::Io, name + ": cannot open (" + std::strerror(errno) + ")");
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, const_cast<std::string*>(&name), on_error,
                                             on_warning);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!info) {
        png_destroy_read_struct(&png, nullptr, nullptr);
        throw Error(ErrorCode::OutOfMemory, name + ": out of memory in libpng");
    }
    Pixels out;
    try {
        png_init_io(png, f.get());
        png_read_info(png, info);
        // Whatever the file holds: 8-bit RGBA.
        png_set_expand(png);
        png_set_strip_16(png);
        png_set_gray_to_rgb(png);
        png_set_add_alpha(png, 0xff, PNG_FILLER_AFTER);
        png_read_update_info(png, info);
        out.width = int(png_get_image_width(png, info));
        out.height = int(png_get_image_height(png, info));
        out.rgba.resize(std::size_t(out.width) * std::size_t(out.height) * 4);
        for (int y = 0; y < out.height; ++y) png_read_row(png, &out.rgba[std::size_t(y) * std::size_t(out.width) * 4], nullptr);
        png_destroy_read_struct(&png, &info, nullptr);
    } catch (...) {
        png_destroy_read_struct(&png, &info, nullptr);
        throw;
    }
    return out;
}

}  // namespace kdskip::png
