// SPDX-License-Identifier: Apache-2.0
// docs/kdtree-spec.md is the project's copy of the tree's definition, the
// contract of every builder; ../shared/spec/kdtree.md is the reference it
// was taken from. Where the shared copy exists (CI has it), the two must
// agree word for word below the copy's header comment.
#include <fstream>
#include <sstream>

#include "test_util.hpp"

namespace kdskip {
namespace {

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

TEST(Spec, AgreesWithTheSharedReference) {
    const auto shared = testing::shared_data().parent_path() / "spec" / "kdtree.md";
    if (!std::filesystem::exists(shared)) GTEST_SKIP() << "no shared spec at " << shared;
    std::string copy = read_text(std::filesystem::path(KDSKIP_SOURCE_DIR) / "docs/kdtree-spec.md");
    const auto end = copy.find("-->\n");
    ASSERT_NE(end, std::string::npos) << "docs/kdtree-spec.md lost its header comment";
    copy.erase(0, end + 4);
    EXPECT_EQ(copy, read_text(shared)) << "docs/kdtree-spec.md and " << shared << " differ";
}

}  // namespace
}  // namespace kdskip
