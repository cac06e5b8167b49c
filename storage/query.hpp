// Internal query helpers over sql::Connection: prepare a statement with its
// parameters bound in order, run it, and map its rows, so that each Store
// member reads as its SQL plus its mapping. Every failure is a StorageError.
#pragma once

#include "storage/database.hpp"
#include "storage/store.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace swinglab::storage::sql {

inline StorageError error(StorageError::Kind kind, std::string message) {
  return StorageError{kind, std::move(message)};
}

// NotFound with the wording every member uses: "no log with id 7".
inline StorageError not_found(std::string_view what, std::int64_t id) {
  return error(StorageError::Kind::NotFound, "no " + std::string(what) + " with id " + std::to_string(id));
}

// A blob parameter; the bytes must outlive the statement.
struct Blob {
  const void* data;
  std::size_t size;
};

inline void bind_one(Statement& s, int i, std::int64_t value) { s.bind(i, value); }
inline void bind_one(Statement& s, int i, std::string_view text) { s.bind(i, text); }
inline void bind_one(Statement& s, int i, const std::string& text) { s.bind(i, std::string_view(text)); }
inline void bind_one(Statement& s, int i, const char* text) { s.bind(i, std::string_view(text)); }
inline void bind_one(Statement& s, int i, const std::optional<std::int64_t>& value) { s.bind(i, value); }
inline void bind_one(Statement& s, int i, const std::optional<std::string>& text) { s.bind(i, text); }
inline void bind_one(Statement& s, int i, Blob blob) { s.bind_blob(i, blob.data, blob.size); }

// The statement with args bound to ?1, ?2, ... in order.
template <typename... Args>
Result<Statement> bound(Connection& db, std::string_view text, const Args&... args) {
  auto statement = db.prepare(text);
  if (!statement) return statement;
  int index = 0;
  (bind_one(*statement, ++index, args), ...);
  return statement;
}

// Runs a statement that returns no rows (or whose rows are ignored).
template <typename... Args>
Result<void> execute(Connection& db, std::string_view text, const Args&... args) {
  auto statement = bound(db, text, args...);
  if (!statement) return std::unexpected(statement.error());
  return statement->run();
}

// A row reader returns T, or Result<T> when a row can be refused (Corrupt).
template <typename T>
struct row_result {
  using type = T;
  static constexpr bool fallible = false;
};
template <typename T>
struct row_result<Result<T>> {
  using type = T;
  static constexpr bool fallible = true;
};
template <typename Read>
using row_of = std::invoke_result_t<Read&, const Statement&>;
template <typename Read>
using row_type = typename row_result<row_of<Read>>::type;

// Every row of a prepared statement, mapped by read.
template <typename Read>
Result<std::vector<row_type<Read>>> collect(Statement& statement, Read read) {
  std::vector<row_type<Read>> rows;
  while (true) {
    auto more = statement.step();
    if (!more) return std::unexpected(more.error());
    if (!*more) return rows;
    if constexpr (row_result<row_of<Read>>::fallible) {
      auto row = read(std::as_const(statement));
      if (!row) return std::unexpected(row.error());
      rows.push_back(std::move(*row));
    } else {
      rows.push_back(read(std::as_const(statement)));
    }
  }
}

// The first row mapped by read, std::nullopt when there is none. The
// statement is stepped to completion (an UPDATE … RETURNING finishes).
template <typename Read>
Result<std::optional<row_type<Read>>> first_row(Statement& statement, Read read) {
  auto more = statement.step();
  if (!more) return std::unexpected(more.error());
  if (!*more) return std::nullopt;
  std::optional<row_type<Read>> value;
  if constexpr (row_result<row_of<Read>>::fallible) {
    auto row = read(std::as_const(statement));
    if (!row) return std::unexpected(row.error());
    value = std::move(*row);
  } else {
    value = read(std::as_const(statement));
  }
  if (auto rest = statement.run(); !rest) return std::unexpected(rest.error());
  return value;
}

template <typename Read, typename... Args>
Result<std::vector<row_type<Read>>> query_all(Connection& db, std::string_view text, Read read,
                                              const Args&... args) {
  auto statement = bound(db, text, args...);
  if (!statement) return std::unexpected(statement.error());
  return collect(*statement, read);
}

template <typename Read, typename... Args>
Result<std::optional<row_type<Read>>> query_optional(Connection& db, std::string_view text, Read read,
                                                     const Args&... args) {
  auto statement = bound(db, text, args...);
  if (!statement) return std::unexpected(statement.error());
  return first_row(*statement, read);
}

// The row, or missing when there was none.
template <typename T>
Result<T> or_error(Result<std::optional<T>> row, StorageError missing) {
  if (!row) return std::unexpected(std::move(row).error());
  if (!*row) return std::unexpected(std::move(missing));
  return std::move(**row);
}

// Exactly one row (a SELECT of a known row, an INSERT … RETURNING), or missing.
template <typename Read, typename... Args>
Result<row_type<Read>> query_one(Connection& db, std::string_view text, Read read, StorageError missing,
                                 const Args&... args) {
  return or_error(query_optional(db, text, read, args...), std::move(missing));
}

// Commits when value holds a result, and returns it; a failed commit wins.
template <typename T>
Result<T> commit(Transaction& transaction, Result<T> value) {
  if (!value) return value;
  if (auto ok = transaction.commit(); !ok) return std::unexpected(std::move(ok).error());
  return value;
}

inline Result<void> commit(Transaction& transaction, Result<void> value) {
  if (!value) return value;
  return transaction.commit();
}

// Single-column readers.
inline std::int64_t int64_column(const Statement& row) { return row.int64_at(0); }
inline std::string text_column(const Statement& row) { return row.text_at(0); }

}  // namespace swinglab::storage::sql
