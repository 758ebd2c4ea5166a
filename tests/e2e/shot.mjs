// Developer tool: screenshot a page of a running server. node tests/e2e/shot.mjs URL NAME [WIDTH]
import { screenshot, startBrowser } from "./harness.mjs";

const [url, name = "shot", width = "1366"] = process.argv.slice(2);
const b = await startBrowser({ width: Number(width) });
const { page, problems } = await b.newPage();
await page.goto(url);
await page.waitForTimeout(Number(process.env.WAIT ?? 2500));
console.log(await screenshot(page, name));
if (problems.length) console.log(problems.join("\n"));
await b.close();
