// The dashboard's data table: a horizontally scrollable `table.data` with one header row.
import { Fragment, type ReactElement, type ReactNode } from "react";

/**
 * A scrollable data table. A string column is a plain `<th scope="col">` with that text; an
 * element column is a header cell of its own (sort buttons, aria-sort). `children` are the rows.
 */
export function DataTable({ testId, className, columns, children }: { testId: string; className?: string; columns: (string | ReactElement)[]; children: ReactNode }) {
  return (
    <div className="table-scroll">
      <table className={className ? `data ${className}` : "data"} data-testid={testId}>
        <thead>
          <tr>
            {columns.map((c, i) =>
              typeof c === "string" ? (
                <th key={i} scope="col">
                  {c}
                </th>
              ) : (
                <Fragment key={i}>{c}</Fragment>
              ),
            )}
          </tr>
        </thead>
        <tbody>{children}</tbody>
      </table>
    </div>
  );
}
