// RFC 6266 download names: an ASCII fallback and the exact UTF-8 name.
#include "server/content_disposition.hpp"

#include <gtest/gtest.h>

namespace swinglab::server {
namespace {

TEST(ContentDisposition, PlainAsciiNameIsTheSameInBothForms) {
  EXPECT_EQ(attachment_disposition("log-7-ardupilot.param"),
            "attachment; filename=\"log-7-ardupilot.param\"; filename*=UTF-8''log-7-ardupilot.param");
}

TEST(ContentDisposition, NonAsciiAndQuotesBecomeOneUnderscoreEachAndArePercentEncoded) {
  EXPECT_EQ(attachment_disposition("Kompa\xC3\x9F \"D\xC3\xBCsseldorf\".csv"),
            "attachment; filename=\"Kompa_ _D_sseldorf_.csv\"; "
            "filename*=UTF-8''Kompa%C3%9F%20%22D%C3%BCsseldorf%22.csv");
}

TEST(ContentDisposition, BackslashPercentAndControlBytesNeverReachTheQuotedString) {
  const std::string header = attachment_disposition(std::string("a\\b%c\r\nd\te\0f;g", 14));
  EXPECT_EQ(header, "attachment; filename=\"a_b_c__d_e_f;g\"; filename*=UTF-8''a%5Cb%25c%0D%0Ad%09e%00f%3Bg");
}

TEST(ContentDisposition, FourByteCharacterAndStrayContinuationByte) {
  // U+1F9ED (compass) is one character: one '_'. A lone continuation byte is
  // not part of a sequence and is replaced on its own.
  EXPECT_EQ(attachment_disposition("\xF0\x9F\xA7\xAD.csv"),
            "attachment; filename=\"_.csv\"; filename*=UTF-8''%F0%9F%A7%AD.csv");
  EXPECT_EQ(attachment_disposition("a\x80" "b"), "attachment; filename=\"a_b\"; filename*=UTF-8''a%80b");
}

TEST(ContentDisposition, EmptyNameGivesEmptyForms) {
  EXPECT_EQ(attachment_disposition(""), "attachment; filename=\"\"; filename*=UTF-8''");
}

}  // namespace
}  // namespace swinglab::server
