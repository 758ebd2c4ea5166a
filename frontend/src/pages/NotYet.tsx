// A page that is visibly not built yet (never a fake): says what it will do and what exists now.
export function NotYet({ title, what, now }: { title: string; what: string; now?: string }) {
  return (
    <section className="panel notavailable" aria-label={title}>
      <h1>{title}</h1>
      <p>
        <strong>Not available yet.</strong> {what}
      </p>
      {now ? <p>{now}</p> : null}
    </section>
  );
}
