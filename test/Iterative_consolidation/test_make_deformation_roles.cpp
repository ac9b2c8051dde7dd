// Tests of include/Iterative_consolidation/make_deformation_roles.h: roles from index sets,
// overlapping and out-of-range indices refused.
#include <Iterative_consolidation/make_deformation_roles.h>

#include <catch2/catch.hpp>

#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_make_deformation_roles_cpp {

using ICon::Deformation_role;

TEST_CASE("make_deformation_roles: handle, deform, the rest static, overlap refused", "[deformation]") {
  const std::vector<int> h = {0, 1, 1}, d = {5, 2};
  const auto r = ICon::make_deformation_roles(7, h, d);
  const std::vector<Deformation_role> expected = {Deformation_role::HANDLE_REGION, Deformation_role::HANDLE_REGION,
                                                  Deformation_role::DEFORM_REGION, Deformation_role::STATIC_REGION,
                                                  Deformation_role::STATIC_REGION, Deformation_role::DEFORM_REGION,
                                                  Deformation_role::STATIC_REGION};
  CHECK(r == expected);
  CHECK_THROWS_AS(ICon::make_deformation_roles(7, std::vector<int>{0, 3}, std::vector<int>{3}), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::make_deformation_roles(7, std::vector<int>{3}, std::vector<int>{4, 3}), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::make_deformation_roles(7, std::vector<int>{7}, std::vector<int>{}), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::make_deformation_roles(7, std::vector<int>{-1}, std::vector<int>{}), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::make_deformation_roles(7, std::vector<std::size_t>{}, std::vector<long>{9}),
                  ICon::Invalid_input);
}

}  // namespace test_make_deformation_roles_cpp
