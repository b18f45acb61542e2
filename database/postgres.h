#pragma once
// The PostgreSQL back end of the knowledge base (database/sql.h), through
// libpq. Internal to database/. Built when libpq is found; otherwise opening a
// PostgreSQL address says that this adaptune was built without it.

#include <memory>
#include <string>

#include "database/sql.h"

namespace adaptune::database::sql {

/// Connects to `address` (a postgresql:// URI or a libpq keyword=value
/// string). Throws DatabaseError: kBadInput for an address libpq cannot
/// parse, kFailure (with the server's or libpq's reason) when the server
/// cannot be reached or refuses the connection. `lock_timeout_ms` bounds how
/// long a writer waits for another's turn (kBusy past it).
std::unique_ptr<Connection> ConnectPostgres(const std::string& address,
                                            int lock_timeout_ms);

/// What messages call `address`: postgresql://USER@HOST:PORT/DB, never the
/// password; empty when libpq cannot parse it.
std::string PostgresDisplayName(const std::string& address);

}  // namespace adaptune::database::sql
