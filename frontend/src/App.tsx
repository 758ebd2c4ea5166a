import { Suspense, lazy, useState } from "react";
import { getToken, setToken } from "./api/client";
import { Loading } from "./components/status";
import { useRoute } from "./router";
import { TunePage } from "./pages/TunePage";
import { Shortcuts } from "./ui/ShortcutHelp";
import { useTheme } from "./ui/theme";

// pages other than Tune load on demand (the Rerun viewer alone is tens of MB of wasm)
const JobsPage = lazy(() => import("./pages/JobsPage"));
const ComparePage = lazy(() => import("./pages/ComparePage"));
const DatasetsPage = lazy(() => import("./pages/DatasetsPage"));
const ModelsPage = lazy(() => import("./pages/ModelsPage"));
const RecordingPage = lazy(() => import("./pages/RecordingPage"));
const ScenePage = lazy(() => import("./pages/ScenePage"));

const PAGES: { id: string; title: string }[] = [
  { id: "tune", title: "Tune" },
  { id: "jobs", title: "Jobs" },
  { id: "compare", title: "Compare" },
  { id: "datasets", title: "Datasets" },
  { id: "models", title: "Models" },
  { id: "recording", title: "Recording" },
  { id: "scene", title: "3-D" },
];

function TokenControl() {
  const [open, setOpen] = useState(false);
  const [value, setValue] = useState(getToken() ?? "");
  return (
    <div className="token">
      <button type="button" className="link small" aria-expanded={open} onClick={() => setOpen(!open)}>
        {getToken() ? "API token set" : "API token"}
      </button>
      {open ? (
        <form
          className="token-form"
          onSubmit={(e) => {
            e.preventDefault();
            setToken(value.trim() || null);
            setOpen(false);
          }}
        >
          <label>
            Bearer token (only if the server sets ESTUNE_API_TOKEN)
            <input type="password" value={value} autoComplete="off" onChange={(e) => setValue(e.target.value)} />
          </label>
          <button type="submit">Save</button>
        </form>
      ) : null}
    </div>
  );
}

/** Light/dark toggle: follows the system setting until overridden (kept in this browser). */
function ThemeToggle({ theme }: { theme: ReturnType<typeof useTheme> }) {
  const label = theme.choice === "system" ? `colours: system (${theme.theme})` : `colours: ${theme.choice}`;
  return (
    <button type="button" className="link small theme-toggle" onClick={theme.toggle} aria-label={`Switch colours, now ${label} (d)`} data-testid="theme-toggle" data-theme={theme.theme} data-choice={theme.choice}>
      {theme.theme === "dark" ? "☾" : "☀"} {label}
    </button>
  );
}

export function App() {
  const route = useRoute();
  const theme = useTheme();
  const page = PAGES.some((p) => p.id === route.page) ? route.page : "tune";
  return (
    <div className="app">
      <header className="topbar">
        <a className="brand" href="#/tune">estune</a>
        <nav aria-label="Pages">
          {PAGES.map((p) => (
            <a key={p.id} href={`#/${p.id}`} aria-current={p.id === page ? "page" : undefined}>
              {p.title}
            </a>
          ))}
        </nav>
        <ThemeToggle theme={theme} />
        <Shortcuts onTheme={theme.toggle} />
        <TokenControl />
      </header>
      <main id="main">
        <Suspense fallback={<Loading what="page" />}>
          {page === "tune" && <TunePage />}
          {page === "jobs" && <JobsPage />}
          {page === "compare" && <ComparePage />}
          {page === "datasets" && <DatasetsPage />}
          {page === "models" && <ModelsPage />}
          {page === "recording" && <RecordingPage />}
          {page === "scene" && <ScenePage />}
        </Suspense>
      </main>
    </div>
  );
}
