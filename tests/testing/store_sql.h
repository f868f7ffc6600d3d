// SQL on a test server's store from beside it, whichever backend the test runs on (the embedded
// file in its data directory, or its PostgreSQL database when COVPLAN_TEST_STORE=postgresql), as
// a crash, an operator or another server would change it.
//
//   testing::StoreSql(dir, "DELETE FROM maps");
#ifndef COVPLAN_TESTS_TESTING_STORE_SQL_H_
#define COVPLAN_TESTS_TESTING_STORE_SQL_H_

#include <string>

namespace covplan::testing {

// Whether this run's test servers store in PostgreSQL (the environment says
// COVPLAN_TEST_STORE=postgresql; ctest's ".postgresql" copies of the end-to-end suites).
bool TestStoreIsPostgres();

// The store location of a test server with data directory `data_dir`: the directory itself, or
// a database named after it on the process's PostgreSQL server (created when missing).
std::string TestStoreLocation(const std::string& data_dir);
// Empties that store (drops the database; the caller removes the directory).
void ResetTestStore(const std::string& data_dir);

// Runs `sql` on the SQLite file `path`: the first column of the first row ("" for none).
std::string SqliteSql(const std::string& path, const std::string& sql);

// Runs `sql` there; the first column of the first row ("" for none). A failure fails the test.
std::string StoreSql(const std::string& data_dir, const std::string& sql);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_STORE_SQL_H_
