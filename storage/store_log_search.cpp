// Store: finding logs by filter, sort and page, and the session, device and
// fleet views over them.
#include "storage/store.hpp"

#include "storage/store_impl.hpp"

#include <utility>

namespace swinglab::storage {
namespace {

// WHERE clause and its text parameters for a LogFilter. Only fixed fragments
// enter the SQL; every value is bound.
struct FilterSql {
  std::string where;
  std::vector<std::string> values;
};

std::string like_pattern(std::string_view text) {
  std::string pattern = "%";
  for (char c : text) {
    if (c == '%' || c == '_' || c == '\\') pattern += '\\';
    pattern += c;
  }
  return pattern + "%";
}

// The filter's WHERE clause; the two engines differ in reading a member of
// a JSON text and in LIKE (case-insensitive for ASCII in SQLite only).
FilterSql filter_sql(const LogFilter& filter, sql::Dialect dialect) {
  const bool sqlite = dialect == sql::Dialect::Sqlite;
  FilterSql out;
  std::vector<std::string> clauses;
  auto add = [&](const std::optional<std::string>& value, const char* clause) {
    if (!value) return;
    clauses.emplace_back(clause);
    out.values.push_back(*value);
  };
  add(filter.device, "device_id = ?");
  add(filter.platform, "platform = ?");
  add(filter.case_label, "case_label = ?");
  add(filter.session, "session_id = ?");
  add(filter.tag, "EXISTS (SELECT 1 FROM log_tags WHERE log_tags.log_id = logs.id AND log_tags.tag = ?)");
  add(filter.uploaded_from, "uploaded_at >= ?");
  add(filter.uploaded_to, "uploaded_at < ?");
  if (filter.outcome && filter.analysis_version) {
    // The outcome rule of LogFilter::outcome, in the order it is stated there;
    // a result without a status member is an "ok" one (older documents).
    clauses.emplace_back(
        std::string("coalesce((SELECT coalesce(") +
        (sqlite ? "json_extract(a.result, '$.status')" : "a.result::jsonb ->> 'status'") +
        ", 'ok') FROM analyses a "
        "WHERE a.log_id = logs.id AND a.analysis_version = ? ORDER BY a.created_at DESC, a.id DESC LIMIT 1), "
        "(SELECT j.state FROM jobs j WHERE j.log_id = logs.id ORDER BY j.created_at DESC, j.id DESC LIMIT 1), "
        "'none') = ?");
    out.values.push_back(*filter.analysis_version);
    out.values.push_back(*filter.outcome);
  }
  if (filter.text) {
    clauses.emplace_back(sqlite ? "(file_name LIKE ? ESCAPE '\\' OR notes LIKE ? ESCAPE '\\')"
                                : "(file_name ILIKE ? ESCAPE '\\' OR notes ILIKE ? ESCAPE '\\')");
    out.values.push_back(like_pattern(*filter.text));
    out.values.push_back(like_pattern(*filter.text));
  }
  for (std::size_t i = 0; i < clauses.size(); ++i) {
    out.where += (i == 0 ? " WHERE " : " AND ") + clauses[i];
  }
  return out;
}

// The statement with the filter's values bound to its first parameters.
Result<sql::Statement> filtered(sql::Connection& db, const std::string& text, const FilterSql& filter) {
  auto statement = db.prepare(text);
  if (!statement) return statement;
  for (std::size_t i = 0; i < filter.values.size(); ++i) {
    statement->bind(static_cast<int>(i + 1), std::string_view(filter.values[i]));
  }
  return statement;
}

const char* sort_column(SortField field) {
  switch (field) {
    case SortField::UploadedAt: return "uploaded_at";
    case SortField::Id: return "id";
    case SortField::FileName: return "file_name";
    case SortField::DeviceId: return "device_id";
    case SortField::CaseLabel: return "case_label";
    case SortField::SampleCount: return "sample_count";
  }
  return "id";
}

Result<std::int64_t> count_matching(sql::Connection& db, const FilterSql& where) {
  auto count = filtered(db, "SELECT count(*) FROM logs" + where.where, where);
  if (!count) return std::unexpected(count.error());
  return sql::or_error(sql::first_row(*count, sql::int64_column),
                       sql::error(StorageError::Kind::Io, "SELECT count(*) returned no row"));
}

Result<std::vector<LogRecord>> page_matching(sql::Connection& db, const FilterSql& where, const Sort& sort,
                                             const Page& page) {
  const char* direction = sort.descending ? " DESC" : " ASC";
  const int limit_index = static_cast<int>(where.values.size()) + 1;
  auto select = filtered(db,
                         std::string("SELECT ") + detail::kLogColumns + " FROM logs" + where.where +
                             " ORDER BY " + sort_column(sort.field) + direction + ", id" + direction +
                             " LIMIT ?" + std::to_string(limit_index) + " OFFSET ?" +
                             std::to_string(limit_index + 1),
                         where);
  if (!select) return std::unexpected(select.error());
  select->bind(limit_index, page.limit);
  select->bind(limit_index + 1, page.offset);
  return detail::with_tags(db, sql::collect(*select, detail::read_log_row));
}

// The logs matching where (one parameter, ?1), oldest first.
Result<std::vector<LogRecord>> logs_where(sql::Connection& db, const char* where, const std::string& value) {
  return detail::with_tags(db, sql::query_all(db,
                                              std::string("SELECT ") + detail::kLogColumns + " FROM logs WHERE " +
                                                  where + " ORDER BY uploaded_at, id",
                                              detail::read_log_row, value));
}

}  // namespace

std::optional<SortField> sort_field_from_string(std::string_view text) {
  for (SortField field : {SortField::UploadedAt, SortField::Id, SortField::FileName, SortField::DeviceId,
                          SortField::CaseLabel, SortField::SampleCount}) {
    if (sort_column(field) == text) return field;
  }
  return std::nullopt;
}

Result<LogPage> Store::find_logs(const LogFilter& filter, const Sort& sort, const Page& page) {
  SWINGLAB_TRY(detail::check_page(page));
  SWINGLAB_LEASE(db);
  const FilterSql where = filter_sql(filter, db.dialect());
  SWINGLAB_BEGIN(transaction, db, Deferred);
  auto total = count_matching(db, where);
  if (!total) return std::unexpected(total.error());
  auto rows = page_matching(db, where, sort, page);
  if (!rows) return std::unexpected(rows.error());
  return LogPage{std::move(*rows), *total};
}

Result<std::vector<std::int64_t>> Store::find_log_ids(const LogFilter& filter) {
  SWINGLAB_LEASE(db);
  const FilterSql where = filter_sql(filter, db.dialect());
  auto select = filtered(db, "SELECT id FROM logs" + where.where + " ORDER BY id", where);
  if (!select) return std::unexpected(select.error());
  return sql::collect(*select, sql::int64_column);
}

Result<std::vector<LogRecord>> Store::logs_in_session(const std::string& session_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  return logs_where(db, "session_id = ?1", session_id);
}

Result<std::vector<LogRecord>> Store::logs_of_device(const std::string& device_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  return logs_where(db, "device_id = ?1", device_id);
}

Result<std::vector<DeviceRecord>> Store::list_devices() {
  SWINGLAB_LEASE(db);
  return sql::query_all(db,
                        "SELECT device_id, count(*), min(uploaded_at), max(uploaded_at) FROM logs "
                        "WHERE device_id <> '' GROUP BY device_id ORDER BY device_id",
                        [](const sql::Statement& row) {
                          return DeviceRecord{row.text_at(0), row.int64_at(1), row.text_at(2), row.text_at(3)};
                        });
}

}  // namespace swinglab::storage
