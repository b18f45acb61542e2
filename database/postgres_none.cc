// The PostgreSQL back end in a build without libpq: an address is refused
// with what to install.
#include "database/postgres.h"

namespace adaptune::database::sql {

std::unique_ptr<Connection> ConnectPostgres(const std::string& address, int) {
  throw DatabaseError(ErrorKind::kBadInput,
                      "--db " + address +
                          ": this adaptune was built without PostgreSQL "
                          "(install libpq-dev and build again)");
}

std::string PostgresDisplayName(const std::string& address) { return address; }

}  // namespace adaptune::database::sql
