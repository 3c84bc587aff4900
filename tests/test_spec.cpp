// SPDX-License-Identifier: Apache-2.0
// docs/kdtree-spec.md is the project's copy of the tree's definition, the
// contract of every builder; ../shared/spec/kdtree.md is the reference it
// was taken from. Where the shared copy exists (CI has it), the two must
// agree word for word below the copy's header comment, up to the marker
// after which the project appends its own extensions (mode label).
#include <fstream>
#include <sstream>
#include <string_view>

#include "test_util.hpp"

namespace kdskip {
namespace {

constexpr std::string_view kExtensionMarker = "\n<!-- kdskip extension: below this line the project's additions -->\n";

std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

TEST(Spec, TheProjectsCopyIsThere) {
    const std::string copy = read_text(std::filesystem::path(KDSKIP_SOURCE_DIR) / "docs/kdtree-spec.md");
    ASSERT_NE(copy.find("# The k-d tree: exact definition"), std::string::npos);
}

TEST(Spec, TheLabelModeExtensionIsAppended) {
    const std::string copy = read_text(std::filesystem::path(KDSKIP_SOURCE_DIR) / "docs/kdtree-spec.md");
    const auto marker = copy.find(kExtensionMarker);
    ASSERT_NE(marker, std::string::npos);
    const auto label = copy.find("- Mode `label`:", marker);
    EXPECT_NE(label, std::string::npos) << "the label mode is not defined below the extension marker";
    EXPECT_EQ(copy.find("- Mode `label`:"), label) << "the label mode is defined above the extension marker";
}

TEST(Spec, AgreesWithTheSharedReference) {
    const auto shared = testing::shared_data().parent_path() / "spec" / "kdtree.md";
    if (!std::filesystem::exists(shared)) GTEST_SKIP() << "no shared spec at " << shared;
    std::string copy = read_text(std::filesystem::path(KDSKIP_SOURCE_DIR) / "docs/kdtree-spec.md");
    const auto end = copy.find("-->\n");
    ASSERT_NE(end, std::string::npos) << "docs/kdtree-spec.md lost its header comment";
    copy.erase(0, end + 4);
    const auto extension = copy.find(kExtensionMarker);
    ASSERT_NE(extension, std::string::npos) << "docs/kdtree-spec.md lost its extension marker";
    copy.erase(extension);
    EXPECT_EQ(copy, read_text(shared)) << "docs/kdtree-spec.md and " << shared << " differ";
}

}  // namespace
}  // namespace kdskip
