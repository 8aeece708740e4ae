// Status and Result: codes, messages, prefixes, and the two early-return macros.
#include "cdkf/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace cdkf {
namespace {

Result<int> Parse(const std::string& s) {
  if (s.empty()) return Status::InvalidArgument("empty");
  return std::stoi(s);
}

// Adds two parsed numbers, returning the first failure.
Result<int> Sum(const std::string& a, const std::string& b) {
  CDKF_ASSIGN_OR_RETURN(const int x, Parse(a));
  CDKF_ASSIGN_OR_RETURN(int y, Parse(b));  // two in one scope: distinct temporaries
  return x + y;
}

Status Check(const std::string& a, int* out) {
  CDKF_ASSIGN_OR_RETURN(*out, Parse(a));  // assigns an existing lvalue
  return Status::Ok();
}

Result<std::unique_ptr<int>> Boxed(int v) { return std::make_unique<int>(v); }

Result<int> Unbox(int v) {
  CDKF_ASSIGN_OR_RETURN(std::unique_ptr<int> p, Boxed(v));  // moves a move-only value out
  return *p;
}

TEST(StatusTest, CodesMessagesAndPrefixes) {
  EXPECT_TRUE(Status::Ok().ok());
  EXPECT_EQ(Status::Ok().ToString(), "OK");
  const Status s = Status::NotFound("x.txt: missing");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kNotFound);
  EXPECT_EQ(s.WithPrefix("loading").message(), "loading: x.txt: missing");
  EXPECT_TRUE(Status::Ok().WithPrefix("loading").ok());
}

TEST(StatusTest, AssignOrReturnPassesValuesAndReturnsTheFirstError) {
  Result<int> ok = Sum("2", "40");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(*ok, 42);
  Result<int> bad = Sum("", "40");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "empty");
  EXPECT_FALSE(Sum("1", "").ok());
  int out = 0;
  EXPECT_TRUE(Check("7", &out).ok());
  EXPECT_EQ(out, 7);
  EXPECT_EQ(Check("", &out).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(out, 7);  // left alone on error
  ASSERT_TRUE(Unbox(5).ok());
  EXPECT_EQ(*Unbox(5), 5);
}

}  // namespace
}  // namespace cdkf
